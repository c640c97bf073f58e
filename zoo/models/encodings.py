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
    """Raw coordinates, unchanged (the "pos enc: none" row of the paper's Table I)."""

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


@ENCODINGS.register("fourier")
class FourierFeatureEncoding(PositionalEncoding):
    """Random Fourier features (Tancik et al. 2020): ``[x, sin(2 pi B x), cos(2 pi B x)]``.

    ``B`` is a fixed ``(n_features, in_features)`` matrix drawn from ``N(0, scale^2)`` with
    ``seed``, saved with the model (a buffer), so a checkpoint decodes the same way anywhere.

    Args:
        n_features: number of random frequencies.
        scale: standard deviation of the frequencies, in cycles per unit (cube side 1).
        include_input: prepend the raw coordinates.
        seed: seed of the frequencies (not the run's seed: two VAEs of a sweep share them).
        in_features: coordinate dimension.

    Shapes: ``(..., in_features) -> (..., 2 * n_features + include_input * in_features)``.

    Example:
        >>> FourierFeatureEncoding(n_features=16)(torch.zeros(2, 5, 3)).shape
        torch.Size([2, 5, 35])
    """

    def __init__(
        self,
        n_features: int = 64,
        scale: float = 4.0,
        include_input: bool = True,
        seed: int = 0,
        in_features: int = 3,
    ) -> None:
        super().__init__(in_features)
        if n_features < 1:
            raise ValueError(f"n_features must be >= 1, got {n_features}")
        generator = torch.Generator().manual_seed(seed)
        freqs = torch.randn(n_features, in_features, generator=generator) * scale
        self.register_buffer("freqs", freqs)
        self.include_input = include_input
        self.out_features = 2 * n_features + in_features * int(include_input)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        angles = 2 * math.pi * x @ self.freqs.T
        parts = [x] if self.include_input else []
        return torch.cat([*parts, angles.sin(), angles.cos()], dim=-1)


@ENCODINGS.register("learnable")
class LearnableEncoding(PositionalEncoding):
    """Learned Fourier features: the sinusoidal encoding's frequencies and phases are trained.

    ``[x, sin(W x + b)]`` with ``W (n_features, in_features)`` initialised like the sinusoidal
    octaves (each feature one axis and one octave ``2^k pi``, phases 0 and pi/2 for sine and
    cosine), so training starts from the sinusoidal encoding and may move away from it.

    Args:
        n_freqs: octaves of the initialisation (``2 * in_features * n_freqs`` features).
        include_input: prepend the raw coordinates.
        in_features: coordinate dimension.

    Shapes: ``(..., in_features) -> (..., in_features * (2 * n_freqs + include_input))``, the
    same as the sinusoidal encoding with the same ``n_freqs``.

    Example:
        >>> enc = LearnableEncoding(n_freqs=4)
        >>> x = torch.rand(2, 5, 3)
        >>> torch.allclose(enc(x), SinusoidalEncoding(n_freqs=4)(x), atol=1e-5)
        True
    """

    def __init__(self, n_freqs: int = 6, include_input: bool = True, in_features: int = 3) -> None:
        super().__init__(in_features)
        if n_freqs < 1:
            raise ValueError(f"n_freqs must be >= 1, got {n_freqs}")
        octaves = math.pi * 2.0 ** torch.arange(n_freqs, dtype=torch.float32)
        # feature order as SinusoidalEncoding: (axis, octave) flattened, sines then cosines
        weight = torch.zeros(in_features * n_freqs, in_features)
        for axis in range(in_features):
            weight[axis * n_freqs : (axis + 1) * n_freqs, axis] = octaves
        self.weight = nn.Parameter(torch.cat([weight, weight]))
        phase = torch.cat([torch.zeros(len(weight)), torch.full((len(weight),), math.pi / 2)])
        self.phase = nn.Parameter(phase)
        self.include_input = include_input
        self.out_features = in_features * (2 * n_freqs + int(include_input))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        features = torch.sin(x @ self.weight.T + self.phase)
        return torch.cat([x, features], dim=-1) if self.include_input else features
