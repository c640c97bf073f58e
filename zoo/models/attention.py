"""Attention over the positions of a 2D or 3D feature map, through
``torch.nn.functional.scaled_dot_product_attention``.

- :class:`SpatialSelfAttention`: every position attends to every other (the UNet's chosen
  resolutions, the VAE's bottleneck).
- :class:`SpatialCrossAttention`: every position attends to a condition's tokens, masked.
- :class:`WindowSelfAttention`: attention inside non-overlapping cubes (squares) of side
  ``window``, the light voxel VAE's detail layer at full resolution.

Each is a residual block with a zero-initialised output projection, so that it starts as the
identity: ``h + proj(attention(norm(h)))``. Feature maps are ``(B, C, *spatial)``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _groups(channels: int, wanted: int = 8) -> int:
    """The largest group count ``<= wanted`` that divides ``channels`` (for GroupNorm)."""
    return next(g for g in range(min(wanted, channels), 0, -1) if channels % g == 0)


def _heads(channels: int, heads: int) -> int:
    if heads < 1 or channels % heads:
        raise ValueError(f"attention heads ({heads}) must divide the channels ({channels})")
    return heads


def split_heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    """``(B, L, C) -> (B, heads, L, C / heads)``."""
    b, n, c = x.shape
    return x.view(b, n, heads, c // heads).transpose(1, 2)


def merge_heads(x: torch.Tensor) -> torch.Tensor:
    """``(B, heads, L, d) -> (B, L, heads * d)``."""
    b, h, n, d = x.shape
    return x.transpose(1, 2).reshape(b, n, h * d)


class SpatialSelfAttention(nn.Module):
    """Multi-head self-attention over all positions of ``(B, C, *spatial)``.

    Args:
        channels: ``C``.
        heads: attention heads (they divide ``C``).

    Example:
        >>> attn = SpatialSelfAttention(16, heads=4)
        >>> attn(torch.randn(2, 16, 4, 4, 4)).shape
        torch.Size([2, 16, 4, 4, 4])
    """

    def __init__(self, channels: int, heads: int = 4) -> None:
        super().__init__()
        self.heads = _heads(channels, heads)
        self.norm = nn.GroupNorm(_groups(channels), channels)
        self.qkv = nn.Linear(channels, 3 * channels)
        self.out = nn.Linear(channels, channels)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def attend(self, tokens: torch.Tensor) -> torch.Tensor:
        """``(B, L, C) -> (B, L, C)``: the attention output before the residual."""
        q, k, v = (split_heads(x, self.heads) for x in self.qkv(tokens).chunk(3, dim=-1))
        return self.out(merge_heads(F.scaled_dot_product_attention(q, k, v)))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        tokens = self.norm(h).flatten(2).transpose(1, 2)
        return h + self.attend(tokens).transpose(1, 2).view_as(h)


class SpatialCrossAttention(nn.Module):
    """Multi-head attention from every position of ``(B, C, *spatial)`` to condition tokens
    ``(B, L, token_dim)``; ``mask (B, L)`` is ``True`` for the tokens to attend to. Every row
    needs at least one real token: classifier-free guidance's null condition is a learned token
    (:mod:`zoo.models.guidance`), never an all-masked row.

    Args:
        channels: ``C``.
        token_dim: the tokens' width.
        heads: attention heads (they divide ``C``).
    """

    def __init__(self, channels: int, token_dim: int, heads: int = 4) -> None:
        super().__init__()
        self.heads = _heads(channels, heads)
        self.norm = nn.GroupNorm(_groups(channels), channels)
        self.q = nn.Linear(channels, channels)
        self.kv = nn.Linear(token_dim, 2 * channels)
        self.out = nn.Linear(channels, channels)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, h: torch.Tensor, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if not bool(mask.any(dim=1).all()):
            raise ValueError("every item needs at least one unmasked condition token")
        query = self.norm(h).flatten(2).transpose(1, 2)
        q = split_heads(self.q(query), self.heads)
        k, v = (split_heads(x, self.heads) for x in self.kv(tokens).chunk(2, dim=-1))
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask[:, None, None, :])
        return h + self.out(merge_heads(out)).transpose(1, 2).view_as(h)


class WindowSelfAttention(nn.Module):
    """Self-attention inside non-overlapping windows of side ``window`` of a 2D or 3D map.

    Cheap at full resolution (each position attends to the ``window**dims`` positions of its
    window); the spatial sizes must be multiples of ``window``.

    Args:
        channels: ``C``.
        window: the windows' side.
        heads: attention heads (they divide ``C``).
    """

    def __init__(self, channels: int, window: int = 4, heads: int = 2) -> None:
        super().__init__()
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.window = window
        self.attention = SpatialSelfAttention(channels, heads)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        b, c, *spatial = h.shape
        w = self.window
        if any(s % w for s in spatial):
            raise ValueError(f"window {w} must divide the spatial sizes {tuple(spatial)}")
        dims = len(spatial)
        counts = [s // w for s in spatial]
        # (B, C, n1, w, n2, w, ...) -> (B * n1 * n2 ..., C, w, w, ...)
        split = h.view(b, c, *[x for n in counts for x in (n, w)])
        order = [0, *range(2, 2 + 2 * dims, 2), 1, *range(3, 3 + 2 * dims, 2)]
        windows = split.permute(order).reshape(-1, c, *([w] * dims))
        out = self.attention(windows).view(b, *counts, c, *([w] * dims))
        back = [0, 1 + dims, *[i for d in range(dims) for i in (1 + d, 2 + dims + d)]]
        return out.permute(back).reshape(h.shape)
