"""Encodings and the occupancy VAE, checked against independent computations."""

from __future__ import annotations

import math

import torch

from zoo.models import OccupancyVAE, SinusoidalEncoding, decode_grid


def test_sinusoidal_encoding_matches_formula():
    enc = SinusoidalEncoding(n_freqs=3)
    x = torch.tensor([[0.1, -0.2, 0.3]])
    out = enc(x)
    assert out.shape == (1, 3 * 7) == (1, enc.out_features)
    k, d = 2, 1  # frequency 2^2 pi of coordinate y
    assert torch.allclose(out[0, 3 + d * 3 + k], torch.tensor(math.sin(4 * math.pi * -0.2)))
    assert torch.allclose(out[0, 3 + 9 + d * 3 + k], torch.tensor(math.cos(4 * math.pi * -0.2)))


def test_kl_matches_torch_distributions():
    mu, logvar = torch.randn(4, 6), torch.randn(4, 6)
    q = torch.distributions.Normal(mu, (0.5 * logvar).exp())
    p = torch.distributions.Normal(torch.zeros(6), torch.ones(6))
    expected = torch.distributions.kl_divergence(q, p).sum(-1)
    assert torch.allclose(OccupancyVAE.kl(mu, logvar), expected, atol=1e-5)


def test_decoder_first_layer_split_equals_a_layer_on_the_concatenation():
    torch.manual_seed(0)
    vae = OccupancyVAE(latent_dim=4, hidden=8, layers=2, encoding=SinusoidalEncoding(2))
    points, z = torch.rand(2, 5, 3) - 0.5, torch.randn(2, 4)
    enc = vae.encoding(points)
    joint = torch.cat([enc, z[:, None].expand(-1, 5, -1)], dim=-1)
    weight = torch.cat([vae.decoder_points.weight, vae.decoder_latent.weight], dim=1)
    h = joint @ weight.T + vae.decoder_points.bias
    assert torch.allclose(vae.decode(points, z), vae.decoder(h).squeeze(-1), atol=1e-6)


def test_encoder_is_invariant_to_point_order():
    vae = OccupancyVAE(latent_dim=4, hidden=8, layers=2)
    points, occ = torch.rand(1, 30, 3) - 0.5, torch.rand(1, 30) > 0.5
    perm = torch.randperm(30)
    mu, _ = vae.encode(points, occ)
    mu_perm, _ = vae.encode(points[:, perm], occ[:, perm])
    assert torch.allclose(mu, mu_perm, atol=1e-6)


def test_decode_grid_is_indexed_x_y_z_at_voxel_centres():
    vae = OccupancyVAE(latent_dim=2, hidden=8, layers=1)
    z = torch.randn(1, 2)
    grid = decode_grid(vae, z, resolution=4, points_per_call=7)
    centre = torch.tensor([[[-0.375 + 0.25 * 3, -0.375 + 0.25 * 1, -0.375 + 0.25 * 2]]])
    assert torch.allclose(grid[0, 3, 1, 2], torch.sigmoid(vae.decode(centre, z))[0, 0])
    many = torch.randn(5, 2)
    assert torch.allclose(
        decode_grid(vae, many, 4, points_per_call=40)[3], decode_grid(vae, many[3:4], 4)[0]
    )


def test_masked_encoding_equals_encoding_the_valid_points_alone():
    torch.manual_seed(0)
    points, occ = torch.rand(2, 12, 3) - 0.5, torch.rand(2, 12) > 0.5
    mask = torch.zeros(2, 12, dtype=torch.bool)
    mask[0, :5], mask[1, 3:12] = True, True
    for pool in ("max", "mean"):
        vae = OccupancyVAE(latent_dim=4, hidden=8, layers=2, pool=pool)
        mu, logvar = vae.encode(points, occ, mask)
        for b in range(2):
            alone = vae.encode(points[b : b + 1, mask[b]], occ[b : b + 1, mask[b]])
            assert torch.allclose(mu[b], alone[0][0], atol=1e-6)
            assert torch.allclose(logvar[b], alone[1][0], atol=1e-6)


def test_latent_every_layer_adds_a_projection_of_z_to_each_hidden_layer():
    torch.manual_seed(0)
    vae = OccupancyVAE(latent_dim=4, hidden=8, layers=3, latent_every_layer=True)
    points, z = torch.rand(2, 5, 3) - 0.5, torch.randn(2, 4)
    linears = [m for m in vae.decoder[1] if isinstance(m, torch.nn.Linear)]
    later = vae.decoder_latent_layers.weight.view(2, 8, 4)  # (layer, hidden, latent)
    h = torch.relu(vae.decoder_points(points) + (z @ vae.decoder_latent.weight.T)[:, None])
    for layer, weight in zip(linears, later, strict=True):
        h = torch.relu(layer(h) + (z @ weight.T)[:, None])
    expected = vae.decoder[2](h).squeeze(-1)
    assert torch.allclose(vae.decode(points, z), expected, atol=1e-6)
    # the gathered path (dense grids, MISE) is the same function
    flat = vae.point_features(points.reshape(-1, 3))
    gathered = vae.decode_gathered(flat, z, torch.arange(2).repeat_interleave(5))
    assert torch.allclose(gathered, expected.flatten(), atol=1e-6)
    # the default decoder (the paper's) feeds z to its first layer only
    assert OccupancyVAE(4, 8, 3).decoder_latent_layers is None


def test_decoding_without_autograd_gives_the_training_paths_logits():
    """Evaluation decodes in place (one addmm a layer, ReLU in place): the same logits as the
    autograd path that training uses, for dense, gathered and grid decoding, and the shared
    point features are left as they were."""
    torch.manual_seed(0)
    vae = OccupancyVAE(8, 32, 4, SinusoidalEncoding(n_freqs=2), latent_every_layer=True).eval()
    z, points = torch.randn(3, 8), torch.rand(3, 50, 3) - 0.5
    features = vae.point_features(points).detach()
    kept = features.clone()
    trained = vae.decode_features(features, z)  # grad enabled: the training path
    with torch.no_grad():
        fast = vae.decode_features(features, z)
        index = torch.tensor([0, 2, 1, 1])
        gathered = vae.decode_gathered(features[0, :4], z, index)
    assert torch.equal(features, kept)
    torch.testing.assert_close(fast, trained.detach(), atol=1e-6, rtol=1e-5)
    expected = torch.stack([vae.decode(points[0, :4], z[i : i + 1])[0, j]
                            for j, i in enumerate(index.tolist())])  # fmt: skip
    torch.testing.assert_close(gathered, expected.detach(), atol=1e-6, rtol=1e-5)
