"""Plain MLP denoiser, ``denoiser/mlp``: the tactile-exploration paper's Table II "MLP" baseline row."""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from zoo.models.denoisers.base import TimeCondEmbedding, VectorDenoiser, zero_init
from zoo.registry import DENOISERS


@DENOISERS.register("mlp")
class MLP(VectorDenoiser):
    """Plain MLP denoiser: ``layers`` hidden ``Linear -> SiLU`` layers, no residuals, no norms.

    The time (+ condition) embedding (:class:`~zoo.models.denoisers.base.TimeCondEmbedding`,
    of size ``hidden``) is either concatenated to the input (``time_mode: concat``) or
    modulates every hidden layer by FiLM, ``silu(W h * (1 + s) + b)`` (``time_mode: film``;
    the FiLM projections are zero-initialised). The output layer is zero-initialised, so the
    initial output is 0.

    Args:
        dim: the latent's number of elements (supplied by the task).
        cond_dim: width of the condition's pooled vector (supplied by the task; 0: none).
        hidden: width of the hidden layers.
        layers: hidden layers (at least 1).
        time_dim: size of the sinusoidal time embedding.
        time_mode: ``concat`` or ``film``.

    Shapes: ``x (B, *shape)`` with ``dim`` elements (flattened), ``t (B,)``, ``cond`` a
    :class:`~zoo.models.condition.Condition` with ``pooled (B, cond_dim)`` -> ``x``'s shape.

    Example:
        >>> net = MLP(dim=8, cond_dim=4, hidden=32, layers=2, time_mode="film")
        >>> net(torch.randn(3, 8), torch.rand(3), torch.randn(3, 4)).shape
        torch.Size([3, 8])
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int = 0,
        hidden: int = 512,
        layers: int = 4,
        time_dim: int = 32,
        time_mode: Literal["concat", "film"] = "concat",
    ) -> None:
        super().__init__(dim, cond_dim)
        if layers < 1:
            raise ValueError(f"MLP needs layers >= 1 hidden layers, got {layers}")
        if time_mode not in ("concat", "film"):
            raise ValueError(f"time_mode must be 'concat' or 'film', got {time_mode!r}")
        self.time_mode = time_mode
        self.embed = TimeCondEmbedding(hidden, cond_dim, time_dim)
        in_dim = dim + (hidden if time_mode == "concat" else 0)
        self.layers = nn.ModuleList(
            nn.Linear(in_dim if i == 0 else hidden, hidden) for i in range(layers)
        )
        self.film = (
            nn.ModuleList(zero_init(nn.Linear(hidden, 2 * hidden)) for _ in range(layers))
            if time_mode == "film"
            else None
        )
        self.out = zero_init(nn.Linear(hidden, dim))

    def denoise(
        self, x: torch.Tensor, t: torch.Tensor, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        emb = self.embed(t, pooled)
        if self.film is None:
            h = torch.cat([x, emb], dim=-1)
            for layer in self.layers:
                h = nn.functional.silu(layer(h))
        else:
            h, emb = x, nn.functional.silu(emb)
            for layer, film in zip(self.layers, self.film, strict=True):
                scale, shift = film(emb).chunk(2, dim=-1)
                h = nn.functional.silu(layer(h) * (1 + scale) + shift)
        return self.out(h)
