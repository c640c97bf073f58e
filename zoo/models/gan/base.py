"""What a conditional GAN's generator and discriminator provide (``generator/<name>``,
``discriminator/<name>``); a plugin adds its own by subclassing these."""

from __future__ import annotations

import torch
from torch import nn


class Generator(nn.Module):
    """``(B, in_channels, H, W)`` condition images -> ``(B, out_channels, S, S)`` generated
    images in ``[-1, 1]``, ``S`` the ``size`` asked for.

    ``bottleneck_channels``: the width of the innermost features, to which a fusion branch
    (:class:`~zoo.models.gan.ClusterFusion`) adds its ``(B, C, h, w)`` map (``fusion``).
    """

    zoo_kind = "generator"
    in_channels: int
    out_channels: int
    bottleneck_channels: int

    def bottleneck_size(self, size: int) -> int:
        """The side ``h`` of the innermost features when generating images of side ``size``."""
        raise NotImplementedError

    def forward(
        self, images: torch.Tensor, size: int, fusion: torch.Tensor | None = None
    ) -> torch.Tensor:
        raise NotImplementedError


class Discriminator(nn.Module):
    """A critic of (condition image, generated or real image) pairs.

    :meth:`features` returns the output of every layer, the last being the critic's scores
    ``(B, 1, h, w)`` (one per patch for a PatchGAN); a pair's score is their mean. Feature
    matching (the Vision2Touch paper, Eq. 5) reads the layers before it. No batch statistics may
    couple the items of a batch: WGAN-GP's gradient penalty is taken per item.
    """

    zoo_kind = "discriminator"

    def features(self, condition: torch.Tensor, images: torch.Tensor) -> list[torch.Tensor]:
        """``condition (B, Cc, H, W)`` resized to the images' ``(B, C, S, S)`` side, joined with
        them -> every layer's output, the scores last."""
        raise NotImplementedError

    def forward(self, condition: torch.Tensor, images: torch.Tensor) -> torch.Tensor:
        """``(B,)``: each pair's score, the mean over its patches."""
        return self.features(condition, images)[-1].mean(dim=(1, 2, 3))
