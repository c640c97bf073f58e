"""Residual MLP denoiser, ``denoiser/resmlp``: the tactile-exploration paper's Table II "ResMLP" row (its best)."""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from zoo.models.denoisers.base import TimeCondEmbedding, VectorDenoiser, zero_init
from zoo.registry import DENOISERS


class FiLMResBlock(nn.Module):
    """Pre-norm residual MLP block modulated by FiLM: ``h + MLP(norm(h) * (1 + s) + b)``.

    The FiLM projection is zero-initialised, so the block starts unmodulated.
    """

    def __init__(self, hidden: int, film_dim: int, dropout: float = 0.0) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(hidden, elementwise_affine=False)
        self.film = zero_init(nn.Linear(film_dim, 2 * hidden))
        self.mlp = nn.Sequential(
            nn.Linear(hidden, hidden), nn.SiLU(), nn.Dropout(dropout), nn.Linear(hidden, hidden)
        )

    def forward(self, h: torch.Tensor, film: torch.Tensor) -> torch.Tensor:
        scale, shift = self.film(film).chunk(2, dim=-1)
        return h + self.mlp(self.norm(h) * (1 + scale) + shift)


@DENOISERS.register("resmlp")
class ResMLP(VectorDenoiser):
    """Residual MLP denoiser (the paper's best: hidden 512, FiLM on a 32-d time embedding).

    The time embedding goes through a small MLP; the condition's linear projection is added to
    it (:class:`~zoo.models.denoisers.base.TimeCondEmbedding`), and the sum modulates every
    block by FiLM (``time_mode: film``). With ``time_mode: concat`` the embedding is
    concatenated to the input instead and the blocks are unmodulated. The output layer is
    zero-initialised, so the initial output is 0.

    Args:
        dim: the latent's number of elements (supplied by the task).
        cond_dim: width of the condition's pooled vector (supplied by the task; 0: none).
        hidden: width of the residual stream.
        blocks: residual blocks.
        time_dim: size of the sinusoidal time embedding.
        time_mode: ``film`` or ``concat``.
        dropout: dropout inside the blocks.

    Shapes: ``x (B, *shape)`` with ``dim`` elements (flattened), ``t (B,)``, ``cond`` a
    :class:`~zoo.models.condition.Condition` with ``pooled (B, cond_dim)`` -> ``x``'s shape.

    Example:
        >>> net = ResMLP(dim=8, cond_dim=4, hidden=32, blocks=2)
        >>> net(torch.randn(3, 8), torch.rand(3), torch.randn(3, 4)).shape
        torch.Size([3, 8])
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int = 0,
        hidden: int = 512,
        blocks: int = 4,
        time_dim: int = 32,
        time_mode: Literal["film", "concat"] = "film",
        dropout: float = 0.0,
    ) -> None:
        super().__init__(dim, cond_dim)
        if time_mode not in ("film", "concat"):
            raise ValueError(f"time_mode must be 'film' or 'concat', got {time_mode!r}")
        self.time_mode = time_mode
        self.embed = TimeCondEmbedding(hidden, cond_dim, time_dim)
        in_dim = dim + (hidden if time_mode == "concat" else 0)
        self.inp = nn.Linear(in_dim, hidden)
        film_dim = hidden if time_mode == "film" else 1
        self.blocks = nn.ModuleList(FiLMResBlock(hidden, film_dim, dropout) for _ in range(blocks))
        self.out = nn.Sequential(nn.LayerNorm(hidden), nn.SiLU(), zero_init(nn.Linear(hidden, dim)))

    def denoise(
        self, x: torch.Tensor, t: torch.Tensor, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        emb = self.embed(t, pooled)
        if self.time_mode == "film":
            h, film = self.inp(x), nn.functional.silu(emb)
        else:
            h, film = self.inp(torch.cat([x, emb], dim=-1)), x.new_zeros(len(x), 1)
        for block in self.blocks:
            h = block(h, film)
        return self.out(h)
