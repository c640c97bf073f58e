"""Positional encodings of 3-D coordinates, registered as ``encoding/<name>``."""

from __future__ import annotations

import math

import torch
from torch import nn

from zoo.registry import ENCODINGS


class PositionalEncoding(nn.Module):
    """Base class: maps coordinates ``(..., in_features)`` to features ``(..., out_features)``.

    A parameter annotated with this class takes an ``encoding`` node in a recipe.
    """

    zoo_kind = "encoding"

    def __init__(self, in_features: int = 3) -> None:
        super().__init__()
        self.in_features = in_features
        self.out_features = in_features


@ENCODINGS.register("none")
class IdentityEncoding(PositionalEncoding):
    """Raw coordinates, unchanged (the "pos enc: none" row of the seed's Table I)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x


@ENCODINGS.register("sinusoidal")
class SinusoidalEncoding(PositionalEncoding):
    """NeRF-style encoding: ``[x, sin(2^k pi x), cos(2^k pi x)]`` for ``k < n_freqs``.

    Args:
        n_freqs: number of octaves; the lowest has period 2 (the cube's side is 1).
        include_input: prepend the raw coordinates.
        in_features: coordinate dimension.

    Shapes: ``(..., in_features) -> (..., in_features * (2 * n_freqs + include_input))``.

    Example:
        >>> SinusoidalEncoding(n_freqs=4)(torch.zeros(2, 5, 3)).shape
        torch.Size([2, 5, 27])
    """

    def __init__(self, n_freqs: int = 6, include_input: bool = True, in_features: int = 3) -> None:
        super().__init__(in_features)
        if n_freqs < 1:
            raise ValueError(f"n_freqs must be >= 1, got {n_freqs}")
        self.include_input = include_input
        freqs = math.pi * 2.0 ** torch.arange(n_freqs, dtype=torch.float32)
        self.register_buffer("freqs", freqs, persistent=False)
        self.out_features = in_features * (2 * n_freqs + int(include_input))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        angles = (x[..., None] * self.freqs).flatten(-2)  # (..., in * n_freqs)
        parts = [x] if self.include_input else []
        return torch.cat([*parts, angles.sin(), angles.cos()], dim=-1)
