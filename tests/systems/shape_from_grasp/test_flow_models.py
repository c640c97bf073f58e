"""Denoiser, flow-matching objective and the contact conditioner, against independent answers."""

from __future__ import annotations

import math

import pytest
import torch

from zoo.models import (
    FlowMatching,
    OccupancyVAE,
    ResMLP,
    SinusoidalTimeEmbedding,
    VAEContactEncoder,
)


class ExactVelocity(torch.nn.Module):
    """The true velocity field of the straight path from a known x0 to a known x1."""

    def __init__(self, x0: torch.Tensor, x1: torch.Tensor) -> None:
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.x0, self.x1 = x0, x1

    def forward(self, x, t, cond):
        return self.x1 - self.x0


def test_time_embedding_matches_formula():
    emb = SinusoidalTimeEmbedding(dim=8)(torch.tensor([0.5]))
    freq = 1000.0 * math.exp(-math.log(10000.0) * 1 / 4)
    assert torch.allclose(emb[0, 1], torch.tensor(math.sin(0.5 * freq)), atol=1e-5)
    assert torch.allclose(emb[0, 5], torch.tensor(math.cos(0.5 * freq)), atol=1e-5)


def test_resmlp_shapes_and_needs_its_condition():
    net = ResMLP(dim=6, cond_dim=3, hidden=16, blocks=2)
    assert net(torch.randn(4, 6), torch.rand(4), torch.randn(4, 3)).shape == (4, 6)
    with pytest.raises(ValueError, match="pass a condition"):
        net(torch.randn(4, 6), torch.rand(4), None)
    concat = ResMLP(dim=6, hidden=16, blocks=1, time_mode="concat")
    assert concat(torch.randn(2, 6), torch.rand(2)).shape == (2, 6)


def test_resmlp_condition_changes_the_output_through_film():
    torch.manual_seed(0)
    net = ResMLP(dim=4, cond_dim=2, hidden=16, blocks=2)
    for p in net.parameters():  # leave the zero init behind
        torch.nn.init.normal_(p, std=0.3)
    x, t = torch.randn(1, 4), torch.rand(1)
    assert not torch.allclose(net(x, t, torch.zeros(1, 2)), net(x, t, torch.ones(1, 2)))


def test_flow_matching_pair_and_target_on_a_known_answer():
    fm = FlowMatching()
    x0, x1 = torch.tensor([[1.0, -1.0]]), torch.tensor([[3.0, 1.0]])
    t, xt, u = fm.pair(x0, x1, torch.tensor([0.25]))
    assert torch.allclose(xt, torch.tensor([[1.5, -0.5]])) and torch.allclose(
        u, torch.tensor([[2.0, 2.0]])
    )
    fm_min = FlowMatching(sigma_min=0.1)
    _, xt, u = fm_min.pair(x0, x1, torch.tensor([1.0]))
    assert torch.allclose(xt, 0.1 * x0 + x1) and torch.allclose(u, x1 - 0.9 * x0)


@pytest.mark.parametrize("sampler", ["euler", "heun"])
@pytest.mark.parametrize("steps", [1, 7])
def test_samplers_follow_the_exact_velocity_to_the_data(sampler, steps):
    x0, x1 = torch.randn(5, 3), torch.randn(5, 3)
    out = FlowMatching(sampler=sampler).sample(ExactVelocity(x0, x1), None, steps, x0=x0)
    assert torch.allclose(out, x1, atol=1e-5)


def test_flow_matching_loss_is_zero_for_the_exact_velocity():
    x0, x1 = torch.randn(5, 3), torch.randn(5, 3)
    assert FlowMatching().loss(ExactVelocity(x0, x1), x1, None, x0=x0).item() < 1e-10


def test_contact_point_set_labels_contacts_offsets_and_fill():
    torch.manual_seed(0)
    enc = VAEContactEncoder(latent_dim=4, cond_dim=8, normal_offset=0.05, n_points=20)
    enc.bind_vae(OccupancyVAE(latent_dim=4, hidden=8, layers=1))
    contacts = torch.tensor([[[0.1, 0.2, 0.3], [0.0, 0.0, 0.4], [9.0, 9.0, 9.0]]])
    normals = torch.tensor([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    mask = torch.tensor([[True, True, False]])
    points, occ = enc.point_set({"contacts": contacts, "normals": normals, "contact_mask": mask})
    assert points.shape == (1, 20, 3) and occ.shape == (1, 20)
    assert torch.allclose(points[0, :2], contacts[0, :2]) and occ[0, :2].all()
    assert torch.allclose(points[0, 3], torch.tensor([0.1, 0.2, 0.35])) and not occ[0, 3]
    assert torch.allclose(points[0, 4], torch.tensor([0.05, 0.0, 0.4]))
    assert occ[0, 2:].sum() == 0  # the padded contact slot and the fill are empty
    assert points.abs().max() <= 0.5  # the padded slot got a random position, not (9, 9, 9)
    cond = enc({"contacts": contacts, "normals": normals, "contact_mask": mask})
    assert cond.pooled.shape == (1, 8)


def test_contact_encoder_refuses_a_vae_of_another_size():
    with pytest.raises(ValueError, match="latent_dim=4 but the VAE's is 8"):
        VAEContactEncoder(latent_dim=4).bind_vae(OccupancyVAE(latent_dim=8, hidden=8, layers=1))


def test_contacts_without_fill_encode_the_measured_points_alone():
    torch.manual_seed(0)
    vae = OccupancyVAE(latent_dim=4, hidden=8, layers=2)
    enc = VAEContactEncoder(latent_dim=4, cond_dim=8, normal_offset=0.05, fill="none")
    enc.bind_vae(vae)
    contacts = torch.tensor([[[0.1, 0.2, 0.3], [0.0, 0.0, 0.4], [9.0, 9.0, 9.0]]])
    normals = torch.tensor([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    batch = {
        "contacts": contacts,
        "normals": normals,
        "contact_mask": torch.tensor([[True, True, False]]),
    }
    points, occ = enc.point_set(batch)
    assert points.shape == (1, 6, 3)  # 3 slots and their offsets, no fill
    measured = torch.tensor(
        [[[0.1, 0.2, 0.3], [0.0, 0.0, 0.4], [0.1, 0.2, 0.35], [0.05, 0.0, 0.4]]]
    )
    expected = vae.encode(measured, torch.tensor([[True, True, False, False]]))[0]
    assert torch.allclose(enc.latent(batch), expected, atol=1e-6)
    # a grasp with no valid contact still encodes to a finite latent
    empty = {**batch, "contact_mask": torch.zeros(1, 3, dtype=torch.bool)}
    assert torch.isfinite(enc.latent(empty)).all()
    with pytest.raises(ValueError, match="fill"):
        VAEContactEncoder(fill="zeros")


def test_logit_normal_times_favour_the_middle_of_the_path():
    from zoo.models.item_random import GLOBAL

    torch.manual_seed(0)
    like = torch.zeros(1)
    t = FlowMatching(time_sampling="logit_normal").training_times(20000, like, GLOBAL)
    u = FlowMatching().training_times(20000, like, GLOBAL)
    assert ((t > 0) & (t < 1)).all()
    middle = torch.sigmoid(torch.tensor([-1.0, 1.0]))  # logit within one standard deviation
    share = ((t > middle[0]) & (t < middle[1])).float().mean()
    assert abs(share - 0.6827) < 0.02
    assert abs(((u > middle[0]) & (u < middle[1])).float().mean() - (middle[1] - middle[0])) < 0.02
    with pytest.raises(ValueError, match="time_sampling"):
        FlowMatching(time_sampling="beta")
