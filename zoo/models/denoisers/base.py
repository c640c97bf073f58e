"""The denoiser contract and the one shared way to embed the time and the condition.

Every denoiser has the signature ``forward(x (B, D), t (B,), cond (B, C) | None) -> (B, D)``
with ``t`` in [0, 1] whatever the objective (flow matching, DDPM, EDM), so any denoiser trains
under any objective.
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.time_embedding import SinusoidalTimeEmbedding


class Denoiser(nn.Module):
    """Base class: ``dim`` is the size of ``x``, ``cond_dim`` that of the condition (0: none).

    A parameter annotated with this class takes a ``denoiser`` node in a recipe; the task
    supplies ``dim`` and ``cond_dim`` from the linked VAE and conditioner when the recipe does
    not.
    """

    zoo_kind = "denoiser"

    def __init__(self, dim: int, cond_dim: int = 0) -> None:
        super().__init__()
        if dim < 1:
            raise ValueError(f"denoiser dim must be >= 1 (the latent size), got {dim}")
        if cond_dim < 0:
            raise ValueError(f"denoiser cond_dim must be >= 0 (0: unconditional), got {cond_dim}")
        self.dim = dim
        self.cond_dim = cond_dim


class TimeCondEmbedding(nn.Module):
    """Embedding of the time and the condition: ``MLP(sinusoid(t)) + Linear(cond)``.

    The sinusoidal features of ``t`` (:class:`~zoo.models.time_embedding.SinusoidalTimeEmbedding`)
    go through ``Linear -> SiLU -> Linear``; when ``cond_dim > 0`` a linear projection of the
    condition is added. A conditional embedding called with ``cond=None`` raises
    ``ValueError``; an unconditional one ignores ``cond``.

    Args:
        out_dim: size of the embedding (and of the MLP's hidden layer).
        cond_dim: size of the condition (0: unconditional).
        time_dim: size of the sinusoidal time features.

    Shapes: ``t (B,)``, ``cond (B, cond_dim)`` -> ``(B, out_dim)``.

    Example:
        >>> emb = TimeCondEmbedding(out_dim=16, cond_dim=4)
        >>> emb(torch.rand(3), torch.randn(3, 4)).shape
        torch.Size([3, 16])
    """

    def __init__(self, out_dim: int, cond_dim: int = 0, time_dim: int = 32) -> None:
        super().__init__()
        self.cond_dim = cond_dim
        self.time = SinusoidalTimeEmbedding(time_dim)
        self.mlp = nn.Sequential(
            nn.Linear(time_dim, out_dim), nn.SiLU(), nn.Linear(out_dim, out_dim)
        )
        self.cond_proj = nn.Linear(cond_dim, out_dim) if cond_dim > 0 else None

    def forward(self, t: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        emb = self.mlp(self.time(t))
        if self.cond_proj is not None:
            if cond is None:
                raise ValueError(
                    f"this denoiser is conditional (cond_dim={self.cond_dim}): pass cond"
                )
            emb = emb + self.cond_proj(cond)
        return emb


def zero_init(layer: nn.Module) -> nn.Module:
    """Set a layer's weight and bias to zero (so that it outputs 0 at the start); returns it."""
    for p in layer.parameters():
        nn.init.zeros_(p)
    return layer
