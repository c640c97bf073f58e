"""Diffusion Transformer denoiser, ``denoiser/dit``: the tactile-exploration paper's Table II "DiT"
rows.

Peebles & Xie 2023 ("Scalable Diffusion Models with Transformers"): transformer blocks with
adaLN-Zero conditioning on the time (+ condition) embedding. Two tokenisations of the latent:
``per_dim`` (one token per latent dimension, the "DiT" row) and ``flat`` (the whole latent as a
single token, the "per latent" row, which performed poorly in the seed).
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from zoo.models.denoisers.base import TimeCondEmbedding, VectorDenoiser, zero_init
from zoo.registry import DENOISERS


def modulate(h: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """``h (B, N, W) * (1 + scale (B, W)) + shift (B, W)``, broadcast over the tokens."""
    return h * (1 + scale[:, None, :]) + shift[:, None, :]


class Attention(nn.Module):
    """Multi-head self-attention over the tokens: ``(B, N, W) -> (B, N, W)``."""

    def __init__(self, width: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        b, n, w = h.shape
        q, k, v = self.qkv(h).view(b, n, 3, self.heads, w // self.heads).permute(2, 0, 3, 1, 4)
        out = nn.functional.scaled_dot_product_attention(q, k, v)
        return self.proj(out.transpose(1, 2).reshape(b, n, w))


class DiTBlock(nn.Module):
    """adaLN-Zero transformer block.

    ``h + g1 * attn(modulate(norm(h), b1, s1))``, then ``h + g2 * mlp(modulate(norm(h), b2, s2))``
    with the six vectors regressed from the embedding by a zero-initialised linear layer, so
    the block starts as the identity.
    """

    def __init__(self, width: int, heads: int, mlp_ratio: float) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.attn = Attention(width, heads)
        self.norm2 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        inner = int(width * mlp_ratio)
        self.mlp = nn.Sequential(
            nn.Linear(width, inner), nn.GELU(approximate="tanh"), nn.Linear(inner, width)
        )
        self.ada = nn.Sequential(nn.SiLU(), zero_init(nn.Linear(width, 6 * width)))

    def forward(self, h: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        b1, s1, g1, b2, s2, g2 = self.ada(emb).chunk(6, dim=-1)
        h = h + g1[:, None, :] * self.attn(modulate(self.norm1(h), b1, s1))
        return h + g2[:, None, :] * self.mlp(modulate(self.norm2(h), b2, s2))


@DENOISERS.register("dit")
class DiT(VectorDenoiser):
    """Diffusion Transformer over the latent, with adaLN-Zero blocks.

    Tokenisation (``tokens``):

    - ``per_dim``: ``D`` tokens, one per latent dimension: each scalar goes through
      ``Linear(1, width)`` and a learned position embedding (one vector per dimension) is
      added; the final layer maps each token back to one scalar.
    - ``flat``: one token, ``Linear(D, width)`` of the whole latent; the final layer maps it
      back to ``D`` values. Self-attention over a single token is only a linear map of it, so
      this is close to a residual MLP with adaLN.

    The time (+ condition) embedding
    (:class:`~zoo.models.denoisers.base.TimeCondEmbedding`, of size ``width``) drives the
    adaLN-Zero modulation of every block and of the final layer; the final linear layer is
    zero-initialised, so the initial output is 0. ``num_tokens`` says how many tokens the
    transformer sees.

    Args:
        dim: the latent's number of elements (supplied by the task).
        cond_dim: width of the condition's pooled vector (supplied by the task; 0: none).
        width: token width.
        depth: transformer blocks.
        heads: attention heads; must divide ``width``.
        tokens: ``per_dim`` or ``flat``.
        time_dim: size of the sinusoidal time embedding.
        mlp_ratio: hidden size of the blocks' MLP relative to ``width``.

    Shapes: ``x (B, *shape)`` with ``dim`` elements (flattened), ``t (B,)``, ``cond`` a
    :class:`~zoo.models.condition.Condition` with ``pooled (B, cond_dim)`` -> ``x``'s shape; the
    transformer's tokens are ``(B, num_tokens, width)`` with ``num_tokens`` = ``dim``
    (``per_dim``) or 1 (``flat``).

    Example:
        >>> net = DiT(dim=8, cond_dim=4, width=32, depth=2, heads=2)
        >>> net.num_tokens
        8
        >>> net(torch.randn(3, 8), torch.rand(3), torch.randn(3, 4)).shape
        torch.Size([3, 8])
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int = 0,
        width: int = 256,
        depth: int = 4,
        heads: int = 4,
        tokens: Literal["per_dim", "flat"] = "per_dim",
        time_dim: int = 32,
        mlp_ratio: float = 4.0,
    ) -> None:
        super().__init__(dim, cond_dim)
        if tokens not in ("per_dim", "flat"):
            raise ValueError(f"tokens must be 'per_dim' or 'flat', got {tokens!r}")
        if heads < 1 or width % heads:
            raise ValueError(
                f"DiT heads={heads} must divide width={width}; choose width as a multiple of heads"
            )
        if depth < 0 or mlp_ratio <= 0:
            raise ValueError(f"DiT needs depth >= 0 and mlp_ratio > 0, got {depth}, {mlp_ratio}")
        self.tokens = tokens
        self.num_tokens = dim if tokens == "per_dim" else 1
        token_in = 1 if tokens == "per_dim" else dim
        self.embed = TimeCondEmbedding(width, cond_dim, time_dim)
        self.inp = nn.Linear(token_in, width)
        self.pos = nn.Parameter(torch.randn(1, dim, width) * 0.02) if tokens == "per_dim" else None
        self.blocks = nn.ModuleList(DiTBlock(width, heads, mlp_ratio) for _ in range(depth))
        self.norm = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.ada = nn.Sequential(nn.SiLU(), zero_init(nn.Linear(width, 2 * width)))
        self.out = zero_init(nn.Linear(width, token_in))

    def denoise(
        self, x: torch.Tensor, t: torch.Tensor, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        emb = self.embed(t, pooled)
        # per_dim: (B, D, 1) -> (B, D, W); flat: (B, D) -> (B, 1, W)
        h = self.inp(x[:, :, None]) + self.pos if self.pos is not None else self.inp(x)[:, None]
        for block in self.blocks:
            h = block(h, emb)
        shift, scale = self.ada(emb).chunk(2, dim=-1)
        out = self.out(modulate(self.norm(h), shift, scale))  # (B, N, token_in)
        return out.reshape(len(x), self.dim)
