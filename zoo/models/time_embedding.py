"""Sinusoidal embedding of the diffusion / flow time ``t`` in [0, 1]."""

from __future__ import annotations

import math

import torch
from torch import nn


class SinusoidalTimeEmbedding(nn.Module):
    """Transformer-style features of a scalar time: ``(B,) -> (B, dim)``.

    ``t`` in [0, 1] is scaled by ``scale`` (1000, as DDPM's step index) before the
    frequencies ``exp(-log(10000) * i / (dim / 2))`` are applied; the first half of the
    features are sines, the second half cosines.
    """

    def __init__(self, dim: int = 32, scale: float = 1000.0) -> None:
        super().__init__()
        if dim % 2:
            raise ValueError(f"time embedding dim must be even, got {dim}")
        half = dim // 2
        freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / half)
        self.register_buffer("freqs", freqs * scale, persistent=False)
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        angles = t.float()[:, None] * self.freqs
        return torch.cat([angles.sin(), angles.cos()], dim=-1)
