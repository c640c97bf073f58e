"""Random numbers keyed by the item: the same numbers for an item whatever batch it is in, through
the objectives' samplers and losses and the VAE conditioners' fill points."""

from __future__ import annotations

import pytest
import torch

from zoo.models import DDPM, EDM, FlowMatching, OccupancyVAE, VAEContactEncoder
from zoo.models.item_random import ItemRandom, key_seed


class Linear(torch.nn.Module):
    """A denoiser whose output depends on each row of its input alone."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        torch.manual_seed(0)
        self.net = torch.nn.Linear(dim + 1, dim)

    def forward(self, x, t, cond):
        return self.net(torch.cat([x, t[:, None]], 1))


def keyed(indices: list[int]) -> ItemRandom:
    return ItemRandom.of(7, "val", "sample", torch.tensor(indices))


def test_an_item_draws_the_same_numbers_alone_or_in_any_batch():
    whole = keyed([0, 1, 2, 3])
    a, b = whole.randn((4, 5)), whole.rand((4, 2, 3))
    shard = keyed([3, 1])
    assert torch.equal(shard.randn((2, 5)), a[[3, 1]])
    assert torch.equal(shard.rand((2, 2, 3)), b[[3, 1]])
    assert not torch.equal(a[0], a[1])  # items differ
    assert not torch.equal(
        keyed([0]).randn((1, 5)), ItemRandom.of(8, "val", "sample", [0]).randn((1, 5))
    )


def test_keys_are_checked_and_seeds_are_stable():
    assert key_seed(0, "val", 3) == key_seed(0, "val", 3) != key_seed(0, "val", 4)
    assert 0 <= key_seed(2**31, "x") < 2**63
    with pytest.raises(ValueError, match="one length"):
        ItemRandom.of(0, torch.arange(3), torch.arange(2))
    with pytest.raises(ValueError, match="first size must be the number of items"):
        keyed([0, 1]).randn((3, 4))


@pytest.mark.parametrize(
    "objective",
    [FlowMatching(), DDPM(timesteps=50, sampler="ancestral"), DDPM(timesteps=50), EDM()],
    ids=["flow_matching", "ddpm-ancestral", "ddpm-ddim", "edm"],
)
def test_samples_and_losses_of_an_item_do_not_depend_on_its_batch(objective):
    net = Linear(3)
    whole = objective.sample(net, None, 5, shape=(4, 3), rng=keyed([0, 1, 2, 3]))
    part = objective.sample(net, None, 5, shape=(2, 3), rng=keyed([2, 0]))
    assert torch.allclose(part, whole[[2, 0]], atol=1e-6)
    x1 = torch.randn(4, 3)
    losses = [
        objective.loss(net, x1[i : i + 1], None, rng=ItemRandom.of(0, "val", "loss", [i]))
        for i in range(4)
    ]
    batch = objective.loss(net, x1, None, rng=ItemRandom.of(0, "val", "loss", torch.arange(4)))
    assert torch.allclose(batch, torch.stack(losses).mean(), atol=1e-6)


def test_the_vae_conditioner_fills_each_grasp_from_its_own_key():
    enc = VAEContactEncoder(latent_dim=4, cond_dim=8, n_points=16)
    enc.bind_vae(OccupancyVAE(latent_dim=4, hidden=8, layers=1))
    batch = {
        "contacts": torch.rand(3, 2, 3) - 0.5,
        "normals": torch.nn.functional.normalize(torch.randn(3, 2, 3), dim=-1),
        "contact_mask": torch.ones(3, 2, dtype=torch.bool),
    }
    rng = ItemRandom.of(0, "train", "condition", torch.tensor([5, 6, 7]))
    points, _ = enc.point_set(batch, rng)
    alone = {k: v[2:] for k, v in batch.items()}
    points_alone, _ = enc.point_set(alone, ItemRandom.of(0, "train", "condition", [7]))
    assert torch.equal(points[2], points_alone[0])
    torch.manual_seed(1)
    drawn_globally, _ = enc.point_set(batch)  # no rng: torch's global generator, as before
    torch.manual_seed(1)
    fill = torch.rand(3, 16, 3) - 0.5
    assert torch.equal(drawn_globally[:, 4:], fill[:, 4:])
