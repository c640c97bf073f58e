"""A small CNN from an RGB image to property values: the Vision2Touch paper's single-image regression baseline."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from zoo.models.attention import _groups


def conv_trunk(in_channels: int, channels: Sequence[int]) -> tuple[nn.Sequential, int]:
    """Per level a stride-2 3×3 convolution, GroupNorm and SiLU, then a 3×3 convolution, GroupNorm
    and SiLU: ``(B, in_channels, S, S)`` -> ``(B, channels[-1], S / 2^levels, ...)``; returns
    the trunk and its output width."""
    layers: list[nn.Module] = []
    width = in_channels
    for c in channels:
        layers += [nn.Conv2d(width, c, 3, stride=2, padding=1), nn.GroupNorm(_groups(c), c)]
        layers += [nn.SiLU(), nn.Conv2d(c, c, 3, padding=1), nn.GroupNorm(_groups(c), c), nn.SiLU()]
        width = c
    return nn.Sequential(*layers), width


class PropertyCNN(nn.Module):
    """``(B, 3, S, S)`` images in [0, 1] -> ``(B, outputs)`` values in ``[0, value_range]``:
    :func:`conv_trunk`, global average pooling, a linear layer and a sigmoid scaled to the range.

    Example:
        >>> PropertyCNN(outputs=15, channels=(8, 16))(torch.rand(2, 3, 32, 32)).shape
        torch.Size([2, 15])
    """

    def __init__(
        self,
        outputs: int = 15,
        channels: Sequence[int] = (32, 64, 128, 256),
        in_channels: int = 3,
        value_range: float = 100.0,
    ) -> None:
        super().__init__()
        self.trunk, width = conv_trunk(in_channels, channels)
        self.head = nn.Linear(width, outputs)
        self.value_range = value_range

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        features = self.trunk(images * 2 - 1).mean(dim=(2, 3))
        return torch.sigmoid(self.head(features)) * self.value_range
