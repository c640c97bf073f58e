"""The denoiser contract and the one shared way to embed the time and the condition.

Every denoiser has the signature ``forward(x (B, *shape), t (B,), cond: Condition | None) ->
(B, *shape)`` with ``t`` in [0, 1] whatever the objective (flow matching, DDPM, EDM), so any
denoiser trains under any objective. It reads the fields of the
:class:`~zoo.models.condition.Condition` it needs.

The task supplies the sizes a denoiser's constructor needs, by parameter name, so that a recipe
node names only the architecture (``denoiser: {name: resmlp, hidden: 512}``):

===================  ======================================================================
parameter            what the task supplies
===================  ======================================================================
``shape``            the latent's shape without the batch: ``(D,)``, ``(C, R, R, R)``, ...
``dim``              the latent's number of elements (``D`` for a vector latent)
``cond_dim``         the width of the condition's ``pooled`` vector (0: none)
``token_dim``        the width of the condition's ``tokens`` (0: none)
``concat_channels``  the channels of the condition's ``concat`` (0: none)
===================  ======================================================================

A denoiser takes the ones it needs; a recipe may still write one, and then it must agree.
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.condition import Condition, pooled_or_none
from zoo.models.time_embedding import SinusoidalTimeEmbedding
from zoo.plugin_api import CHANGES


class Denoiser(nn.Module):
    """Base class of denoisers: ``forward(x, t, cond) -> same shape as x`` (module docstring).

    A parameter annotated with this class (or ``Factory[Denoiser]``) takes a ``denoiser`` node
    in a recipe.
    """

    zoo_kind = "denoiser"

    def __init__(self, *args: object, **kwargs: object) -> None:
        if args or kwargs:  # a plugin of plugin API 1: Denoiser(dim, cond_dim)
            raise CHANGES["denoiser_sizes"].error(type(self).__qualname__)
        super().__init__()


class VectorDenoiser(Denoiser):
    """Base class of the MLP family: denoisers of the latent as one flat vector.

    ``x (B, *shape)`` is flattened to ``(B, dim)`` and the condition's ``pooled`` vector
    ``(B, cond_dim)`` is read (a plain tensor is taken as that vector); subclasses implement
    :meth:`denoise` on those and the output is reshaped back to ``x``'s shape.

    Args:
        dim: the latent's number of elements (supplied by the task).
        cond_dim: width of the pooled condition (supplied by the task; 0: unconditional).
    """

    def __init__(self, dim: int, cond_dim: int = 0) -> None:
        super().__init__()
        if dim < 1:
            raise ValueError(f"denoiser dim must be >= 1 (the latent size), got {dim}")
        if cond_dim < 0:
            raise ValueError(f"denoiser cond_dim must be >= 0 (0: unconditional), got {cond_dim}")
        self.dim = dim
        self.cond_dim = cond_dim

    def forward(
        self, x: torch.Tensor, t: torch.Tensor, cond: Condition | torch.Tensor | None = None
    ) -> torch.Tensor:
        flat = x.flatten(1)
        if flat.shape[1] != self.dim:
            raise ValueError(
                f"{type(self).__name__} was built for {self.dim} latent elements, got x of shape "
                f"{tuple(x.shape)}"
            )
        return self.denoise(flat, t, pooled_or_none(cond)).view_as(x)

    def denoise(
        self, x: torch.Tensor, t: torch.Tensor, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        """``x (B, dim)``, ``t (B,)``, ``pooled (B, cond_dim)`` or ``None`` -> ``(B, dim)``."""
        raise NotImplementedError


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
                    f"this denoiser is conditional (cond_dim={self.cond_dim}): pass a condition "
                    "with a pooled vector"
                )
            emb = emb + self.cond_proj(cond)
        return emb


def zero_init(layer: nn.Module) -> nn.Module:
    """Set a layer's weight and bias to zero (so that it outputs 0 at the start); returns it."""
    for p in layer.parameters():
        nn.init.zeros_(p)
    return layer
