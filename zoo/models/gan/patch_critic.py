"""pix2pix's PatchGAN as a Wasserstein critic, ``discriminator/patchgan`` (Isola et al. 2017;
the Vision2Touch paper, Sec. 3.3): a score per overlapping patch of the (condition, image) pair.

With ``layers`` stride-2 convolutions of kernel 4, then two of stride 1, every score sees a
square of the input whose side :func:`receptive_field` computes: 70 for ``layers: 3`` (the
Vision2Touch paper's, at its size: inputs of 128² and more), 34 for ``layers: 2`` (the CPU recipe's, on
75² codes: a 70-pixel patch would be nearly the whole image), 16 for 1.

No batch normalisation: WGAN-GP penalises each item's gradient, which batch statistics would
couple to the other items'. ``norm`` is ``instance`` (the WGAN-GP paper's layer-norm
alternative per channel), ``layer`` (GroupNorm with one group: a layer norm over channels and
positions) or ``none``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.gan.base import Discriminator
from zoo.registry import DISCRIMINATORS


def receptive_field(layers: nn.Module) -> int:
    """The side of the input square that one output of ``layers`` (a stack of square
    convolutions, in the order they apply) depends on: ``r ← (r - 1) stride + kernel``, from the
    output back to the input."""
    r = 1
    for conv in reversed([m for m in layers.modules() if isinstance(m, nn.Conv2d)]):
        r = (r - 1) * conv.stride[0] + conv.kernel_size[0]
    return r


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "instance":
        return nn.InstanceNorm2d(channels, affine=True)
    if kind == "layer":
        return nn.GroupNorm(1, channels)
    if kind == "none":
        return nn.Identity()
    raise ValueError(
        f"critic norm must be 'instance', 'layer' or 'none' (never batch), got {kind!r}"
    )


@DISCRIMINATORS.register("patchgan")
class PatchCritic(Discriminator):
    """``condition (B, Cc, H, W)`` and ``images (B, C, S, S)`` -> per-patch scores.

    Args:
        condition_channels: channels of the condition images (3: RGB in [0, 1]).
        image_channels: channels of the judged images (1: a code in [-1, 1]).
        channels: the first layer's width; each stride-2 layer doubles it (up to 8×).
        layers: stride-2 layers (3: a 70 × 70 receptive field).
        norm: ``instance``, ``layer`` or ``none`` after each convolution but the first and
            the last.

    Example:
        >>> critic = PatchCritic(channels=8, layers=2)
        >>> critic.receptive_field
        34
        >>> critic(torch.rand(2, 3, 64, 64), torch.rand(2, 1, 75, 75)).shape
        torch.Size([2])
    """

    def __init__(
        self,
        condition_channels: int = 3,
        image_channels: int = 1,
        channels: int = 64,
        layers: int = 3,
        norm: str = "instance",
    ) -> None:
        super().__init__()
        if layers < 1:
            raise ValueError(f"critic layers must be >= 1, got {layers}")
        blocks: list[nn.Module] = []
        width = condition_channels + image_channels
        for i in range(layers + 1):  # `layers` of stride 2, one of stride 1
            out = channels * min(2**i, 8)
            stride = 2 if i < layers else 1
            blocks.append(
                nn.Sequential(
                    nn.Conv2d(width, out, 4, stride=stride, padding=1),
                    nn.Identity() if i == 0 else _norm(norm, out),
                    nn.LeakyReLU(0.2),
                )
            )
            width = out
        blocks.append(nn.Conv2d(width, 1, 4, stride=1, padding=1))  # the scores
        self.blocks = nn.ModuleList(blocks)
        self.receptive_field = receptive_field(self.blocks)

    def features(self, condition: torch.Tensor, images: torch.Tensor) -> list[torch.Tensor]:
        side = images.shape[-2:]
        if condition.shape[-2:] != side:
            condition = F.interpolate(condition, size=side, mode="bilinear", align_corners=False)
        x = torch.cat([condition * 2 - 1, images], dim=1)
        out = []
        for block in self.blocks:
            x = block(x)
            out.append(x)
        return out
