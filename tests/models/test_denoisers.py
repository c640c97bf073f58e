"""Every registered denoiser: the contract, the zero start, conditioning, and that it learns."""

from __future__ import annotations

import pytest
import torch

from zoo.models.denoisers import MLP, DiT, ResMLP, UNet1D
from zoo.registry import DENOISERS

ZOO_DENOISERS = sorted(e.name for e in DENOISERS.entries() if e.source == "zoo")
# the MLP family of vector latents; denoiser/unet (spatial latents) has tests/models/test_unet_attention.py,
# denoiser/resnet_unet tests/systems/world_model/test_cascade.py
VECTOR_DENOISERS = [n for n in ZOO_DENOISERS if n not in ("unet", "resnet_unet")]

# Tiny sizes per registered name, so that the tests stay fast on a CPU.
TINY = {
    "mlp": {"hidden": 32, "layers": 2},
    "resmlp": {"hidden": 32, "blocks": 2},
    "unet1d": {"channels": 8, "levels": 2, "groups": 4},
    "dit": {"width": 32, "depth": 2, "heads": 2},
}

# The variants of the paper's Table II, each trained below.
VARIANTS = {
    "mlp-concat": ("mlp", {"time_mode": "concat"}),
    "mlp-film": ("mlp", {"time_mode": "film"}),
    "resmlp-film": ("resmlp", {"time_mode": "film"}),
    "resmlp-concat": ("resmlp", {"time_mode": "concat"}),
    "unet1d": ("unet1d", {}),
    "dit-per_dim": ("dit", {"tokens": "per_dim"}),
    "dit-flat": ("dit", {"tokens": "flat"}),
}


def build(name: str, dim: int = 32, cond_dim: int = 0, **overrides):
    return DENOISERS.build({"name": name, "dim": dim, "cond_dim": cond_dim, **overrides})


def test_importing_the_package_registers_all_of_table_two():
    assert ZOO_DENOISERS == ["dit", "mlp", "resmlp", "resnet_unet", "unet", "unet1d"]
    assert set(TINY) == set(VECTOR_DENOISERS)


@pytest.mark.parametrize("name", VECTOR_DENOISERS)
@pytest.mark.parametrize("cond_dim", [0, 8])
def test_builds_from_a_node_at_its_defaults_and_keeps_the_contract(name, cond_dim):
    net = build(name, cond_dim=cond_dim)
    assert (net.dim, net.cond_dim) == (32, cond_dim)
    x, t = torch.randn(3, 32), torch.rand(3)
    cond = torch.randn(3, cond_dim) if cond_dim else None
    out = net(x, t, cond)
    assert out.shape == (3, 32)
    assert torch.equal(out, torch.zeros_like(out))  # zero-init output: training starts from 0
    if cond_dim:
        with pytest.raises(ValueError, match="pass a condition"):
            net(x, t, None)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_time_and_condition_change_the_output(variant):
    name, kw = VARIANTS[variant]
    torch.manual_seed(0)
    net = build(name, dim=16, cond_dim=4, **TINY[name], **kw)
    for p in net.parameters():  # leave the zero init behind
        torch.nn.init.normal_(p, std=0.2)
    x, t, cond = torch.randn(2, 16), torch.full((2,), 0.3), torch.randn(2, 4)
    out = net(x, t, cond)
    assert torch.isfinite(out).all()
    assert not torch.allclose(out, net(x, t, cond + 1.0), atol=1e-4)
    assert not torch.allclose(out, net(x, t + 0.4, cond), atol=1e-4)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_flow_matching_loss_goes_down(variant):
    name, kw = VARIANTS[variant]
    torch.manual_seed(0)
    dim = 16
    # Toy data: two modes, x1 = +-mu + small noise, with a different mu per dimension.
    mu = 2.0 * torch.randn(dim)
    signs = torch.randint(0, 2, (256, 1)).float() * 2 - 1
    data = signs * mu + 0.1 * torch.randn(256, dim)
    net = build(name, dim=dim, **TINY[name], **kw)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    losses = []
    for _ in range(100):
        x1 = data[torch.randint(0, len(data), (64,))]
        x0, t = torch.randn_like(x1), torch.rand(len(x1))
        xt = (1 - t[:, None]) * x0 + t[:, None] * x1
        loss = (net(xt, t) - (x1 - x0)).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    first, last = sum(losses[:10]) / 10, sum(losses[-10:]) / 10
    # Over seeds 0-3 last / first is 0.23-0.57 (DiT per_dim is the slowest starter).
    assert last < 0.75 * first, f"{variant}: mean loss {first:.3f} -> {last:.3f}"


@pytest.mark.parametrize(("tokens", "expected"), [("per_dim", 12), ("flat", 1)])
def test_dit_sees_one_token_per_dimension_or_one_in_all(tokens, expected):
    net = DiT(dim=12, width=16, depth=1, heads=2, tokens=tokens)
    seen = []
    net.blocks[0].register_forward_hook(lambda mod, args, out: seen.append(out.shape))
    net(torch.randn(5, 12), torch.rand(5))
    assert net.num_tokens == expected and seen == [torch.Size([5, expected, 16])]


@pytest.mark.parametrize(("dim", "levels", "padded"), [(7, 2, 8), (9, 3, 16), (32, 2, 32)])
def test_unet1d_pads_a_dim_that_is_not_a_multiple_of_two_to_the_levels(dim, levels, padded):
    net = UNet1D(dim=dim, channels=8, levels=levels, groups=4)
    for p in net.parameters():
        torch.nn.init.normal_(p, std=0.2)
    x = torch.randn(2, dim)
    assert net.padded_dim == padded and net(x, torch.rand(2)).shape == (2, dim)


def test_bad_sizes_say_what_to_change():
    with pytest.raises(ValueError, match="heads=3 must divide width=32"):
        DiT(dim=8, width=32, heads=3)
    with pytest.raises(ValueError, match="groups=8 must divide channels=12"):
        UNet1D(dim=8, channels=12)
    with pytest.raises(ValueError, match="layers >= 1"):
        MLP(dim=8, layers=0)
    with pytest.raises(ValueError, match="time_mode"):
        ResMLP(dim=8, time_mode="add")  # type: ignore[arg-type]


@pytest.mark.parametrize("name", VECTOR_DENOISERS)
def test_the_mlp_family_denoises_a_latent_of_any_shape_as_its_flat_vector(name):
    """x (B, 2, 4, 4) is the flat (B, 32) vector to these denoisers, and a Condition's pooled
    vector is the condition they read."""
    from zoo.models.condition import Condition

    torch.manual_seed(0)
    net = build(name, dim=32, cond_dim=8, **TINY[name])
    for p in net.parameters():  # leave the zero start, so that the output depends on x
        torch.nn.init.normal_(p, std=0.1)
    x, t, pooled = torch.randn(3, 2, 4, 4), torch.rand(3), torch.randn(3, 8)
    out = net(x, t, Condition(pooled=pooled, tokens=torch.randn(3, 5, 7)))
    assert out.shape == x.shape
    assert torch.allclose(out.flatten(1), net(x.flatten(1), t, pooled), atol=1e-6)
    with pytest.raises(ValueError, match="built for 32 latent elements, got x of shape"):
        net(torch.randn(3, 33), t, pooled)
