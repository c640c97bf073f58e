"""pix2pix's U-Net generator, ``generator/unet`` (Isola et al. 2017; the Vision2Touch paper, Sec.
3.3): an encoder of stride-2 convolutions and a decoder of stride-2 transposed convolutions, with a
skip between encoder layer ``i`` and decoder layer ``n - i``.

A code image's side need not be a power of two (the Vision2Touch paper's GASF field is 75 × 75): the
condition image is resized (bilinear) to the working side ``W``, the smallest multiple of
``2^depth`` at least the asked side ``S``, and the output is the top-left ``S × S`` of the
``W × W`` one, as a field padded to ``W`` would be read.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.attention import _groups
from zoo.models.gan.base import Generator
from zoo.registry import GENERATORS


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "group":
        return nn.GroupNorm(_groups(channels), channels)
    if kind == "none":
        return nn.Identity()
    raise ValueError(f"norm must be 'group' or 'none', got {kind!r}")


@GENERATORS.register("unet")
class UNetGenerator(Generator):
    """``(B, in_channels, H, W)`` images in [0, 1] -> ``(B, out_channels, S, S)`` in [-1, 1].

    Args:
        in_channels: channels of the condition images (3: RGB).
        out_channels: channels of the generated images (1: a GASF code).
        channels: encoder widths, one per stride-2 level (the depth is their number; the
            bottleneck has ``channels[-1]``).
        norm: ``group`` (GroupNorm, per item) or ``none`` after each inner convolution.

    Example:
        >>> net = UNetGenerator(channels=(8, 16, 32))
        >>> net(torch.rand(2, 3, 64, 64), size=75).shape
        torch.Size([2, 1, 75, 75])
    """

    def __init__(
        self,
        in_channels: int = 3,
        out_channels: int = 1,
        channels: Sequence[int] = (64, 128, 256, 512),
        norm: str = "group",
    ) -> None:
        super().__init__()
        channels = [int(c) for c in channels]
        if not channels or min(channels) < 1:
            raise ValueError(
                f"generator.channels must be a non-empty list of widths, got {channels}"
            )
        self.in_channels, self.out_channels = in_channels, out_channels
        self.bottleneck_channels = channels[-1]
        self.depth = len(channels)
        self.down = nn.ModuleList()
        width = in_channels
        for i, c in enumerate(channels):
            first = i == 0
            self.down.append(
                nn.Sequential(
                    nn.Conv2d(width, c, 4, stride=2, padding=1),
                    nn.Identity() if first else _norm(norm, c),
                    nn.LeakyReLU(0.2),
                )
            )
            width = c
        self.up = nn.ModuleList()
        for i in range(self.depth - 1, 0, -1):  # to the side of encoder layer i - 1
            skip = channels[i] if i < self.depth - 1 else 0  # the bottleneck has no skip
            self.up.append(
                nn.Sequential(
                    nn.ConvTranspose2d(channels[i] + skip, channels[i - 1], 4, stride=2, padding=1),
                    _norm(norm, channels[i - 1]),
                    nn.ReLU(),
                )
            )
        outer_in = channels[0] * (2 if self.depth > 1 else 1)
        self.out = nn.ConvTranspose2d(outer_in, out_channels, 4, stride=2, padding=1)

    def working_size(self, size: int) -> int:
        """``W``: the smallest multiple of ``2^depth`` that is at least ``size``."""
        step = 2**self.depth
        return -(-size // step) * step

    def bottleneck_size(self, size: int) -> int:
        return self.working_size(size) // 2**self.depth

    def forward(
        self, images: torch.Tensor, size: int, fusion: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``images (B, in_channels, H, W)`` in [0, 1], ``fusion (B, bottleneck_channels, h, h)``
        added to the bottleneck -> ``(B, out_channels, size, size)``."""
        work = self.working_size(size)
        x = images * 2 - 1
        if x.shape[-2:] != (work, work):
            x = F.interpolate(x, size=(work, work), mode="bilinear", align_corners=False)
        skips = []
        for layer in self.down:
            x = layer(x)
            skips.append(x)
        if fusion is not None:
            if fusion.shape[1:] != x.shape[1:]:
                raise ValueError(
                    f"the fusion map {tuple(fusion.shape[1:])} must match the bottleneck "
                    f"{tuple(x.shape[1:])}"
                )
            x = x + fusion
        for j, layer in enumerate(self.up):
            if j > 0:
                x = torch.cat([x, skips[self.depth - 1 - j]], dim=1)
            x = layer(x)
        if self.depth > 1:
            x = torch.cat([x, skips[0]], dim=1)
        return torch.tanh(self.out(x))[..., :size, :size]
