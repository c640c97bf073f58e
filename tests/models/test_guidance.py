"""Classifier-free guidance: scale 1 is the conditional output, 0 the unconditional one, any
other scale the linear combination; condition dropout replaces a share of the items."""

from __future__ import annotations

import pytest
import torch

from zoo.models.condition import Condition, ConditionSizes
from zoo.models.denoisers import UNet
from zoo.models.guidance import GuidedDenoiser, NullCondition
from zoo.models.item_random import ItemRandom
from zoo.models.objectives import DDPM, EDM, FlowMatching


def setup_net():
    torch.manual_seed(0)
    net = UNet(shape=(2, 4, 4, 4), channels=8, heads=2, cond_dim=6, token_dim=6)
    for p in net.parameters():  # the output projection starts at zero: make it speak
        torch.nn.init.normal_(p, std=0.2)
    null = NullCondition(ConditionSizes(pooled=6, tokens=6), p_uncond=0.5)
    torch.nn.init.normal_(null.pooled)
    torch.nn.init.normal_(null.token)
    cond = Condition(pooled=torch.randn(3, 6), tokens=torch.randn(3, 2, 6))
    return net, null, cond, torch.randn(3, 2, 4, 4, 4), torch.rand(3)


def test_scale_one_is_conditional_and_zero_is_unconditional():
    net, null, cond, x, t = setup_net()
    conditional = net(x, t, cond)
    unconditional = net(x, t, null.null_like(cond))
    assert not torch.allclose(conditional, unconditional)
    assert torch.allclose(GuidedDenoiser(net, null, 1.0)(x, t, cond), conditional)
    assert torch.allclose(GuidedDenoiser(net, null, 0.0)(x, t, cond), unconditional, atol=1e-5)
    guided = GuidedDenoiser(net, null, 3.0)(x, t, cond)
    expected = unconditional + 3.0 * (conditional - unconditional)
    assert torch.allclose(guided, expected, atol=1e-4)
    with pytest.raises(ValueError, match=">= 0"):
        GuidedDenoiser(net, null, -1.0)


def test_null_condition_is_a_learned_token_never_an_all_masked_row():
    _, null, cond, _, _ = setup_net()
    empty = null.null_like(cond)
    assert empty.mask.tolist() == [[True, False]] * 3
    assert torch.equal(empty.tokens[:, 0], null.token.expand(3, -1))
    assert torch.equal(empty.pooled, null.pooled.expand(3, -1))


def test_dropout_replaces_the_items_its_numbers_pick():
    _, null, _, _, _ = setup_net()
    n = 400
    cond = Condition(pooled=torch.randn(n, 6), tokens=torch.randn(n, 1, 6))
    rng = ItemRandom.of(0, "train", torch.arange(n))
    dropped = null.drop(cond, rng)
    u = ItemRandom.of(0, "train", torch.arange(n)).rand((n,))
    is_null = (dropped.pooled == null.pooled).all(dim=1)
    assert torch.equal(is_null, u < 0.5)
    assert 0.4 < is_null.float().mean() < 0.6
    kept = ~is_null
    assert torch.equal(dropped.tokens[kept], cond.tokens[kept])
    assert NullCondition(ConditionSizes(pooled=6), p_uncond=0.0).drop(cond) is cond


@pytest.mark.parametrize(
    "objective",
    [
        FlowMatching(sampler="heun"),
        DDPM(prediction="v"),
        DDPM(prediction="eps", sampler="ancestral"),
        EDM(),
    ],
    ids=["flow_matching-heun", "ddpm-v", "ddpm-ancestral", "edm"],
)
def test_every_sampler_samples_the_guided_model(objective):
    """Through each objective's sampler, scale 1 samples the conditional model, 0 the
    unconditional one, and 3 neither."""
    net, null, cond, _, _ = setup_net()

    def sample(denoiser, condition):
        rng = ItemRandom.of(0, "val", "sample", torch.arange(3))
        return objective.sample(denoiser, condition, 3, shape=(3, 2, 4, 4, 4), rng=rng)

    conditional, unconditional = sample(net, cond), sample(net, null.null_like(cond))
    assert torch.allclose(sample(GuidedDenoiser(net, null, 1.0), cond), conditional)
    assert torch.allclose(sample(GuidedDenoiser(net, null, 0.0), cond), unconditional, atol=1e-5)
    guided = sample(GuidedDenoiser(net, null, 3.0), cond)
    assert not torch.allclose(guided, conditional, atol=1e-3)
    assert not torch.allclose(guided, unconditional, atol=1e-3)
