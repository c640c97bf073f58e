"""ResNet-34 (He et al. 2016) as an encoder of feature maps, with torchvision's parameter names,
so that torchvision's ImageNet weight file (``resnet34-b627a593.pth``) loads into it from a
local path: zoo does not depend on torchvision (its registry builds do not load beside the CPU
torch here), and nothing is downloaded.

The first convolution may take more than 3 channels (a denoiser's input stacks a noisy frame
and K past frames); :func:`load_resnet_weights` spreads a 3-channel kernel over them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import torch
from torch import nn

from zoo.errors import UsageError

#: blocks of each of the four stages of a ResNet-34
RESNET34_LAYERS = (3, 4, 6, 3)
#: channels of the stem and of each stage's output
RESNET34_WIDTHS = (64, 64, 128, 256, 512)


class BasicBlock(nn.Module):
    """Two 3x3 convolutions with batch norm and a residual connection (torchvision's names:
    ``conv1``, ``bn1``, ``conv2``, ``bn2``, ``downsample.0`` and ``downsample.1``)."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(c_out)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(c_out)
        self.downsample = (
            nn.Sequential(
                nn.Conv2d(c_in, c_out, 1, stride=stride, bias=False), nn.BatchNorm2d(c_out)
            )
            if stride != 1 or c_in != c_out
            else None
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        skip = x if self.downsample is None else self.downsample(x)
        return self.relu(y + skip)


class ResNet34Encoder(nn.Module):
    """ResNet-34 without its classifier, returning the feature map of the stem and of each stage.

    Args:
        in_channels: channels of the input (3 for RGB).

    Shapes: ``x (B, in_channels, H, W)`` -> five maps: ``(B, 64, H/2, W/2)`` (the stem, before
    its max pooling), ``(B, 64, H/4, W/4)``, ``(B, 128, H/8, W/8)``, ``(B, 256, H/16, W/16)``,
    ``(B, 512, H/32, W/32)``; ``H`` and ``W`` must be multiples of 32.

    Example:
        >>> enc = ResNet34Encoder(in_channels=6)
        >>> [f.shape[1:] for f in enc(torch.rand(1, 6, 32, 32))][-1]
        torch.Size([512, 1, 1])
    """

    def __init__(self, in_channels: int = 3) -> None:
        super().__init__()
        if in_channels < 1:
            raise ValueError(f"in_channels must be at least 1, got {in_channels}")
        self.in_channels = in_channels
        self.conv1 = nn.Conv2d(in_channels, 64, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        width = 64
        for i, (blocks, out) in enumerate(zip(RESNET34_LAYERS, RESNET34_WIDTHS[1:], strict=True)):
            stride = 1 if i == 0 else 2
            layer = [BasicBlock(width, out, stride)] + [
                BasicBlock(out, out) for _ in range(blocks - 1)
            ]
            setattr(self, f"layer{i + 1}", nn.Sequential(*layer))
            width = out

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        if x.shape[-1] % 32 or x.shape[-2] % 32:
            raise ValueError(f"a ResNet-34 encoder halves its input 5 times; got {tuple(x.shape)}")
        stem = self.relu(self.bn1(self.conv1(x)))
        h = self.maxpool(stem)
        features = [stem]
        for i in range(1, 5):
            h = getattr(self, f"layer{i}")(h)
            features.append(h)
        return features


def read_weight_file(path: str | Path) -> dict[str, torch.Tensor]:
    """The state dict of a torchvision weight file (``torch.save`` of a state dict), read
    without unpickling code.

    Raises:
        UsageError: in one line, when the file is missing or is no state dict.
    """
    file = Path(path).expanduser()
    if not file.is_file():
        raise UsageError(
            f"ResNet-34 weight file {file} not found: download torchvision's "
            "resnet34-b627a593.pth (ImageNet) to that path, or set the denoiser's weights: null"
        )
    try:
        state = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 -- any unreadable file gets the same one line
        raise UsageError(f"{file} is not a readable PyTorch weight file: {exc}") from exc
    if not isinstance(state, Mapping) or not all(
        isinstance(v, torch.Tensor) for v in state.values()
    ):
        raise UsageError(f"{file} holds no state dict of tensors")
    return dict(state)


def load_resnet_weights(
    encoder: ResNet34Encoder, state: Mapping[str, torch.Tensor], source: str
) -> None:
    """Load a ResNet-34 state dict (torchvision's names; ``fc.*`` ignored) into ``encoder``.

    A first-convolution kernel of other input channels (3 for ImageNet's RGB) is spread over the
    encoder's ``n`` channels so that a stack of identical images gives the same response: tiled
    colour by colour, ``W'[:, j] = W[:, j mod c] * c / n``, when ``c`` divides ``n`` (a noisy
    frame and K past frames: ``3 (K + 1)``), else summed over its colours and shared evenly,
    ``W'[:, j] = sum_i W[:, i] / n`` (exact for grey images). BatchNorm's ``num_batches_tracked``
    counters, absent from torchvision's older weight files (ImageNet's among them), are kept
    as they are.

    Raises:
        UsageError: naming ``source`` and the first missing or misshapen parameter.
    """
    state = {k: v for k, v in state.items() if not k.startswith("fc.")}
    kernel = state.get("conv1.weight")
    n = encoder.in_channels
    if kernel is not None and kernel.dim() == 4 and kernel.shape[1] != n:
        c = kernel.shape[1]
        if n % c == 0:
            state["conv1.weight"] = kernel[:, torch.arange(n) % c] * (c / n)
        else:
            state["conv1.weight"] = kernel.sum(1, keepdim=True).expand(-1, n, -1, -1) / n
    own = encoder.state_dict()
    for key in own:
        if key.endswith("num_batches_tracked"):
            state.setdefault(key, own[key])
    missing = [k for k in own if k not in state]
    misshapen = [k for k in own if k in state and state[k].shape != own[k].shape]
    if missing or misshapen:
        first = (missing or misshapen)[0]
        what = "lacks" if missing else "has another shape for"
        raise UsageError(f"{source} {what} the ResNet-34 parameter {first!r}: is it a ResNet-34?")
    encoder.load_state_dict({k: state[k] for k in own})
