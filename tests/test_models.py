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
