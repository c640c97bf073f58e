"""The pre-grasp paper's 3D convolutional VAE of occupancy grids, ``vae/voxel``: ``R^3 -> (C, R/4,
R/4, R/4)``.

Both of the paper's implementations (its Sec. 5.1), behind ``variant``:

- ``xcube`` (after XCube's VAE, adapted to dense grids): two convolutions per level, average
  pooling down, self-attention at the bottleneck, and up-sampling by a transposed convolution
  whose output is gated by a learned mask (XCube predicts which child voxels exist; densely,
  a sigmoid gate per voxel).
- ``light``: one convolution per level, max pooling down, nearest-neighbour up-sampling, and
  window self-attention at full resolution at the end for detail. The pre-grasp paper found it
  sharper and 4x smaller. Its implementation 2 "otherwise matches" implementation 1, the
  bottleneck's attention included: ``bottleneck_attention: true`` adds it (the default, off,
  is zoo's light VAE as it was).

Every level halves the grid; ``channels`` has one entry per resolution, the first at ``R``, so
two levels down (three entries) map ``32^3`` to ``8^3``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.attention import SpatialSelfAttention, WindowSelfAttention, _groups
from zoo.registry import VAES

Variant = Literal["light", "xcube"]


def conv_block(c_in: int, c_out: int, convs: int) -> nn.Sequential:
    """``convs`` times ``Conv3d(3) -> GroupNorm -> SiLU``."""
    layers: list[nn.Module] = []
    for i in range(convs):
        layers += [
            nn.Conv3d(c_in if i == 0 else c_out, c_out, 3, padding=1),
            nn.GroupNorm(_groups(c_out), c_out),
            nn.SiLU(),
        ]
    return nn.Sequential(*layers)


class MaskedUpsample(nn.Module):
    """XCube-style up-sampling, densely: ``ConvTranspose3d(2, stride 2)`` features gated by a
    learned per-voxel mask ``sigmoid(Conv3d(1x1))``."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.up = nn.ConvTranspose3d(c_in, c_out, 2, stride=2)
        self.mask = nn.Conv3d(c_out, 1, 1)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        h = self.up(h)
        return h * torch.sigmoid(self.mask(h))


class NearestUpsample(nn.Module):
    """Nearest-neighbour unpooling by 2, then a 1x1 convolution to ``c_out`` channels."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.proj = nn.Conv3d(c_in, c_out, 1)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return self.proj(F.interpolate(h, scale_factor=2.0, mode="nearest"))


@VAES.register("voxel")
class VoxelVAE(nn.Module):
    """3D convolutional VAE of occupancy grids (module docstring).

    Args:
        variant: ``light`` or ``xcube``.
        resolution: the grids' side ``R`` (a multiple of ``2 ** (len(channels) - 1)``).
        channels: channels at each resolution, from ``R`` down to the latent's.
        latent_channels: the latent's channels ``C`` (the seed: 4).
        heads: attention heads (at the bottleneck, and in ``light``'s windows).
        window: ``light``'s attention window side at full resolution.
        bottleneck_attention: self-attention at the bottleneck, after the encoder's last level
            and before the decoder's first (``null``: the variant's own, on for ``xcube``, off
            for ``light``).

    Shapes:
        ``encode(grid (B, R, R, R)) -> (mu, logvar)``, each ``(B, C, r, r, r)``,
        ``r = R / 2 ** (len(channels) - 1)``; ``decode(z (B, C, r, r, r)) -> logits
        (B, R, R, R)``.

    Example:
        >>> vae = VoxelVAE(resolution=16, channels=(8, 16), latent_channels=4)
        >>> mu, logvar = vae.encode(torch.rand(2, 16, 16, 16) > 0.5)
        >>> mu.shape, vae.decode(mu).shape
        (torch.Size([2, 4, 8, 8, 8]), torch.Size([2, 16, 16, 16]))
    """

    zoo_kind = "vae"

    def __init__(
        self,
        variant: Variant = "light",
        resolution: int = 32,
        channels: Sequence[int] = (16, 32, 64),
        latent_channels: int = 4,
        heads: int = 4,
        window: int = 4,
        bottleneck_attention: bool | None = None,
    ) -> None:
        super().__init__()
        if variant not in ("light", "xcube"):
            raise ValueError(f"variant must be 'light' or 'xcube', got {variant!r}")
        channels = [int(c) for c in channels]
        if len(channels) < 1 or min(channels) < 1 or latent_channels < 1:
            raise ValueError("channels needs at least one entry, all sizes >= 1")
        factor = 2 ** (len(channels) - 1)
        if resolution % factor:
            raise ValueError(
                f"{len(channels) - 1} levels down need a resolution divisible by {factor}, "
                f"got {resolution}"
            )
        if variant == "light" and (window < 1 or resolution % window):
            raise ValueError(f"window ({window}) must divide the resolution ({resolution})")
        self.variant = variant
        self.resolution = resolution
        self.latent_channels = latent_channels
        self.latent_resolution = resolution // factor
        if bottleneck_attention is None:
            bottleneck_attention = variant == "xcube"
        self.bottleneck_attention = bool(bottleneck_attention)
        convs = 2 if variant == "xcube" else 1
        pool = nn.AvgPool3d(2) if variant == "xcube" else nn.MaxPool3d(2)
        up = MaskedUpsample if variant == "xcube" else NearestUpsample

        enc: list[nn.Module] = [conv_block(1, channels[0], convs)]
        for c_in, c_out in zip(channels[:-1], channels[1:], strict=True):
            enc += [pool, conv_block(c_in, c_out, convs)]
        if self.bottleneck_attention:
            enc.append(SpatialSelfAttention(channels[-1], heads))
        self.encoder = nn.Sequential(*enc)
        self.to_moments = nn.Conv3d(channels[-1], 2 * latent_channels, 1)

        dec: list[nn.Module] = [conv_block(latent_channels, channels[-1], convs)]
        if self.bottleneck_attention:
            dec.append(SpatialSelfAttention(channels[-1], heads))
        for c_in, c_out in zip(channels[:0:-1], channels[-2::-1], strict=True):
            dec += [up(c_in, c_out), conv_block(c_out, c_out, convs)]
        if variant == "light":
            dec.append(
                WindowSelfAttention(channels[0], window, heads=_heads_for(channels[0], heads))
            )
        self.decoder = nn.Sequential(*dec)
        self.to_logits = nn.Conv3d(channels[0], 1, 1)

    @property
    def latent_shape(self) -> tuple[int, int, int, int]:
        """``(C, r, r, r)``."""
        r = self.latent_resolution
        return (self.latent_channels, r, r, r)

    def _check_grid(self, grid: torch.Tensor) -> None:
        r = self.resolution
        if grid.dim() != 4 or tuple(grid.shape[1:]) != (r, r, r):
            raise ValueError(f"expected grids (B, {r}, {r}, {r}), got shape {tuple(grid.shape)}")

    def encode(self, grid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Posterior mean and log-variance ``(B, C, r, r, r)`` of occupancy grids, the input
        mapped from {0, 1} to {-1, 1}."""
        self._check_grid(grid)
        x = grid.to(self.to_moments.weight.dtype)[:, None] * 2 - 1
        mu, logvar = self.to_moments(self.encoder(x)).chunk(2, dim=1)
        return mu, logvar.clamp(-30.0, 20.0)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Occupancy logits ``(B, R, R, R)`` of latents ``(B, C, r, r, r)``."""
        if tuple(z.shape[1:]) != self.latent_shape:
            raise ValueError(f"expected latents (B, {self.latent_shape}), got {tuple(z.shape)}")
        return self.to_logits(self.decoder(z))[:, 0]

    @staticmethod
    def sample_posterior(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
        return mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)

    @staticmethod
    def kl(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
        """KL(q || N(0, I)) per item, summed over the latent's elements: ``(B,)``."""
        return 0.5 * (mu.pow(2) + logvar.exp() - 1 - logvar).flatten(1).sum(1)


def _heads_for(channels: int, heads: int) -> int:
    """``heads``, lowered until it divides ``channels``."""
    return next(h for h in range(min(heads, channels), 0, -1) if channels % h == 0)
