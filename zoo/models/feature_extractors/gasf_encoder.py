"""A small convolutional encoder of code images, ``feature_extractor/code_encoder``: FID's
feature network where Inception's weights cannot be downloaded.

It is the encoder of an autoencoder (:class:`CodeAutoencoder`) trained on the real training
code images in its own stage (``task/code_features``, ``recipes/gasf_features.yaml``) and reused
by hash: its features describe what real codes look like, as Inception's describe ImageNet
photographs. An FID computed with it is comparable between runs that share that stage (the same
recipe hash), not with Inception FIDs or between different feature stages.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.feature_extractors.base import FeatureExtractor
from zoo.models.property_cnn import conv_trunk
from zoo.registry import FEATURE_EXTRACTORS


@FEATURE_EXTRACTORS.register("code_encoder")
class CodeEncoder(FeatureExtractor):
    """``(B, in_channels, S, S)`` code images in [-1, 1] -> ``(B, features)``: a stride-2
    convolutional trunk, global average pooling and a linear layer.

    Args:
        in_channels: channels of the code images (1 for GASF).
        channels: channels per level of the trunk.
        features: the feature width (FID's dimension).

    Example:
        >>> CodeEncoder(channels=(8, 16), features=32)(torch.rand(2, 1, 75, 75)).shape
        torch.Size([2, 32])
    """

    trained_in_stage = True

    def __init__(
        self, in_channels: int = 1, channels: Sequence[int] = (32, 64, 128), features: int = 64
    ) -> None:
        super().__init__()
        self.trunk, width = conv_trunk(in_channels, channels)
        self.head = nn.Linear(width, features)
        self.num_features = features
        self.levels = len(channels)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(images.to(self.head.weight.dtype)).mean(dim=(2, 3)))


class CodeAutoencoder(nn.Module):
    """:class:`CodeEncoder` and a decoder back to ``(B, in_channels, S, S)``: the features, a
    linear layer to a ``(width, s, s)`` map (``s = ceil(S / 2^levels)``), transposed
    convolutions up, bilinear resize to ``S`` and ``tanh``."""

    def __init__(self, encoder: CodeEncoder, size: int) -> None:
        super().__init__()
        self.encoder = encoder
        self.size = size
        widths = [m.out_channels for m in encoder.trunk if isinstance(m, nn.Conv2d)][::2]
        self.start = -(-size // 2**encoder.levels)
        self.project = nn.Linear(encoder.num_features, widths[-1] * self.start**2)
        ups: list[nn.Module] = []
        for a, b in zip(widths[::-1], [*widths[::-1][1:], 16], strict=True):
            ups += [nn.ConvTranspose2d(a, b, 4, stride=2, padding=1), nn.SiLU()]
        self.up = nn.Sequential(*ups)
        self.out = nn.Conv2d(16, encoder.trunk[0].in_channels, 3, padding=1)
        self.widths = widths

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        z = self.project(self.encoder(images))
        x = self.up(z.view(len(z), self.widths[-1], self.start, self.start))
        x = F.interpolate(x, size=(self.size, self.size), mode="bilinear", align_corners=False)
        return torch.tanh(self.out(x))
