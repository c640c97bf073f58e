"""The one 2D/3D UNet (denoiser/unet) and its attention blocks: attention equals a naive
softmax(QK^T / sqrt(d)) V, the UNet keeps its shapes, starts at zero and reads its condition."""

from __future__ import annotations

import math

import pytest
import torch

from zoo.models.attention import SpatialCrossAttention, SpatialSelfAttention, WindowSelfAttention
from zoo.models.condition import Condition
from zoo.models.denoisers import UNet


def naive_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask=None) -> torch.Tensor:
    """softmax(QK^T / sqrt(d)) V per head, by loops over items and heads: ``(B, H, L, d)``."""
    out = torch.zeros_like(q)
    for b in range(q.shape[0]):
        for h in range(q.shape[1]):
            scores = q[b, h] @ k[b, h].T / math.sqrt(q.shape[-1])
            if mask is not None:
                scores = scores.masked_fill(~mask[b][None, :], float("-inf"))
            out[b, h] = torch.softmax(scores, dim=-1) @ v[b, h]
    return out


def heads(x: torch.Tensor, n: int) -> torch.Tensor:
    b, length, c = x.shape
    return x.view(b, length, n, c // n).transpose(1, 2)


def unheads(x: torch.Tensor) -> torch.Tensor:
    b, n, length, d = x.shape
    return x.transpose(1, 2).reshape(b, length, n * d)


def randomized(module: torch.nn.Module) -> torch.nn.Module:
    """The module with every parameter random (the output projections start at zero)."""
    torch.manual_seed(0)
    for p in module.parameters():
        torch.nn.init.normal_(p, std=0.3)
    return module


def test_self_attention_equals_naive_softmax_attention():
    attn = randomized(SpatialSelfAttention(8, heads=2))
    h = torch.randn(2, 8, 3, 3, 2)
    tokens = attn.norm(h).flatten(2).transpose(1, 2)
    q, k, v = (heads(x, 2) for x in attn.qkv(tokens).chunk(3, dim=-1))
    expected = h + attn.out(unheads(naive_attention(q, k, v))).transpose(1, 2).view_as(h)
    assert torch.allclose(attn(h), expected, atol=1e-5)


def test_cross_attention_equals_naive_attention_and_ignores_masked_tokens():
    attn = randomized(SpatialCrossAttention(8, token_dim=6, heads=2))
    h = torch.randn(2, 8, 4, 4)
    tokens = torch.randn(2, 3, 6)
    mask = torch.tensor([[True, True, False], [True, False, False]])
    query = attn.norm(h).flatten(2).transpose(1, 2)
    q = heads(attn.q(query), 2)
    k, v = (heads(x, 2) for x in attn.kv(tokens).chunk(2, dim=-1))
    expected = h + attn.out(unheads(naive_attention(q, k, v, mask))).transpose(1, 2).view_as(h)
    out = attn(h, tokens, mask)
    assert torch.allclose(out, expected, atol=1e-5)
    changed = tokens.clone()
    changed[~mask] = 100.0  # what a masked token holds does not matter
    assert torch.allclose(attn(h, changed, mask), out, atol=1e-5)
    with pytest.raises(ValueError, match="at least one unmasked"):
        attn(h, tokens, torch.zeros(2, 3, dtype=torch.bool))


def test_window_attention_attends_within_each_window_only():
    attn = randomized(WindowSelfAttention(4, window=2, heads=2))
    h = torch.randn(1, 4, 4, 4, 4)
    out = attn(h)
    # each 2^3 window alone through the inner attention gives the same values
    window = h[:, :, 2:4, 0:2, 2:4]
    assert torch.allclose(out[:, :, 2:4, 0:2, 2:4], attn.attention(window), atol=1e-5)
    changed = h.clone()
    changed[:, :, :2] += 5.0  # another window's content does not reach this one
    assert torch.allclose(attn(changed)[:, :, 2:4], out[:, :, 2:4], atol=1e-5)
    with pytest.raises(ValueError, match="must divide"):
        attn(torch.randn(1, 4, 3, 4, 4))


@pytest.mark.parametrize(
    "shape, mult, blocks, attention",
    [
        ((4, 8, 8, 8), (1, 2), 1, (1,)),
        ((3, 16, 16), (1, 2), 1, (1,)),
        ((4, 8, 8, 8), (1, 2, 4), 2, (1, 2)),
        ((3, 8, 8), (1,), 2, (0,)),
    ],
    ids=["3d-voxel-latent", "2d-image-latent", "3d-three-levels-two-blocks", "2d-one-level"],
)
def test_unet_keeps_the_shape_and_starts_at_zero(shape, mult, blocks, attention):
    net = UNet(shape=shape, channels=8, channel_mult=mult, blocks=blocks, attention_levels=attention,
               heads=2)  # fmt: skip
    assert net.dims == len(shape) - 1
    x = torch.randn(2, *shape)
    out = net(x, torch.rand(2))
    assert out.shape == x.shape
    assert torch.count_nonzero(out) == 0  # zero-initialised output convolution


def test_unet_reads_every_condition_field():
    cond = Condition(
        pooled=torch.randn(2, 5),
        tokens=torch.randn(2, 3, 6),
        mask=torch.tensor([[True, False, True], [True, True, True]]),
        concat=torch.randn(2, 2, 8, 8),
    )
    for embedding in ("scale_shift", "multiplicative"):
        net = randomized(
            UNet(
                shape=(3, 8, 8),
                channels=8,
                heads=2,
                embedding=embedding,
                cond_dim=5,
                token_dim=6,
                concat_channels=2,
            )  # fmt: skip
        )
        x, t = torch.randn(2, 3, 8, 8), torch.rand(2)
        out = net(x, t, cond)
        for field in ("pooled", "tokens", "concat"):
            other = Condition(
                **{
                    **{f: getattr(cond, f) for f in ("pooled", "tokens", "mask", "concat")},
                    field: getattr(cond, field) + 1.0,
                }
            )
            assert not torch.allclose(net(x, t, other), out), (embedding, field)
        with pytest.raises(ValueError, match="reads the condition's pooled"):
            net(x, t, Condition(tokens=cond.tokens, concat=cond.concat))


def test_unet_refuses_sizes_its_levels_cannot_halve():
    with pytest.raises(ValueError, match="must divide"):
        UNet(shape=(4, 6, 6, 6), channel_mult=(1, 2, 2))
    with pytest.raises(ValueError, match="dims"):
        UNet(shape=(4, 8, 8, 8), dims=2)
