"""A UNet whose encoder is a ResNet-34, ``denoiser/resnet_unet``: the visual-prediction paper's
pretrained option.

The encoder (:class:`~zoo.models.resnet.ResNet34Encoder`, torchvision's parameter names) reads
the noisy frame with the condition's ``concat`` channels (the past frames) stacked on it; the
time and the condition enter by FiLM right after its bottleneck (the paper's choice), and again
in every residual block of the decoder (``denoiser/unet``'s :class:`ResBlock`), which climbs
back to the input's size through the encoder's five feature maps and one of the input itself.

Its encoder starts from ImageNet (``weights:``, torchvision's ``resnet34-b627a593.pth`` on the
disk, read when a fit starts: :meth:`ResNetUNet.load_weight_file`) or from another stage's
encoder (a world model's ``pretrained_stage``, through :meth:`ResNetUNet.load_encoder`);
otherwise from scratch. A trained checkpoint carries its weights and never reads the file again.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.attention import _groups
from zoo.models.condition import Condition
from zoo.models.denoisers.base import Denoiser, zero_init
from zoo.models.denoisers.unet import Embedding, Level, embedding_mlps
from zoo.models.resnet import (
    RESNET34_WIDTHS,
    ResNet34Encoder,
    load_resnet_weights,
    read_weight_file,
)
from zoo.registry import DENOISERS


@DENOISERS.register("resnet_unet")
class ResNetUNet(Denoiser):
    """UNet denoiser of 2D latents ``(C, H, W)`` with a ResNet-34 encoder (module docstring).

    Args:
        shape: the latent's shape ``(C, H, W)`` (supplied by the task); ``H`` and ``W``
            multiples of 32.
        decoder_channels: channels of the decoder's levels from ``H/16`` up to ``H`` (five).
        blocks: residual blocks per decoder level.
        embedding: ``multiplicative`` (the visual-prediction paper's ``h' = FC(a) h + FC(t)``) or
        ``scale_shift``. time_dim: width of the sinusoidal time features; the embedding is
        ``emb_dim``. emb_dim: width of the time and condition embeddings. weights: a torchvision
        ResNet-34 weight file to start the encoder from when a fit starts
            (``null``: none); checked when the recipe is composed.
        cond_dim: width of the condition's pooled vector (supplied; 0: none).
        concat_channels: channels of the condition's ``concat`` (supplied; 0: none).

    Shapes: ``x (B, C, H, W)``, ``t (B,)`` in [0, 1] -> ``(B, C, H, W)``.

    Example:
        >>> net = ResNetUNet(shape=(3, 32, 32), decoder_channels=(32, 32, 16, 16, 8))
        >>> net(torch.randn(2, 3, 32, 32), torch.rand(2)).shape
        torch.Size([2, 3, 32, 32])
    """

    #: settings of this denoiser at a tiny size, in place of its task's ``denoiser.`` ones
    tiny: tuple[str, ...] = ("decoder_channels=[8,8,8,8,8]",)

    def __init__(
        self,
        shape: Sequence[int],
        decoder_channels: Sequence[int] = (256, 128, 64, 32, 32),
        blocks: int = 1,
        embedding: Embedding = "multiplicative",
        time_dim: int = 64,
        emb_dim: int = 256,
        weights: str | None = None,
        cond_dim: int = 0,
        concat_channels: int = 0,
    ) -> None:
        super().__init__()
        shape = tuple(int(s) for s in shape)
        if len(shape) != 3 or shape[1] % 32 or shape[2] % 32:
            raise ValueError(
                f"denoiser/resnet_unet takes 2D latents (C, H, W) with H and W multiples of 32 "
                f"(a ResNet-34 halves them 5 times); got {shape}: use frame_size 32, 64, ..."
            )
        if len(decoder_channels) != 5 or min(decoder_channels) < 1 or blocks < 1:
            raise ValueError(
                "decoder_channels needs five widths (H/16 up to H) and blocks must be >= 1, got "
                f"{list(decoder_channels)} and {blocks}"
            )
        self.shape = shape
        self.cond_dim = cond_dim
        self.concat_channels = concat_channels
        self.encoder = ResNet34Encoder(shape[0] + concat_channels)
        self.weights = weights
        self.time, self.film = embedding_mlps(time_dim, emb_dim, cond_dim)
        bottleneck = RESNET34_WIDTHS[-1]
        # FiLM right after the bottleneck, h' = (1 + FC(c)) h + FC(t), the scale zero-initialised
        self.bottleneck_shift = nn.Linear(emb_dim, bottleneck)
        self.bottleneck_scale = zero_init(nn.Linear(emb_dim, bottleneck)) if cond_dim else None
        common = {"emb_dim": emb_dim, "embedding": embedding, "dropout": 0.0, "heads": 1}
        self.input_skip = nn.Conv2d(shape[0] + concat_channels, decoder_channels[-1], 3, padding=1)
        skips = [*reversed(RESNET34_WIDTHS[:-1]), decoder_channels[-1]]  # H/16 .. H/2, then H
        self.up = nn.ModuleList()
        width = bottleneck
        for skip, w in zip(skips, decoder_channels, strict=True):
            self.up.append(
                Level(2, width + skip, w, blocks, attention=False, token_dim=0, **common)
            )
            width = w
        self.norm_out = nn.GroupNorm(_groups(width), width)
        self.conv_out = zero_init(nn.Conv2d(width, shape[0], 3, padding=1))

    def check_weight_file(self) -> None:
        """Raise a one-line :class:`~zoo.errors.UsageError` when :attr:`weights` names no file."""
        if self.weights and not Path(self.weights).expanduser().is_file():
            read_weight_file(self.weights)  # raises, saying where to put the file

    def load_weight_file(self) -> None:
        """Start the encoder from :attr:`weights`, when set (a task calls it before training)."""
        if self.weights:
            self.load_encoder(read_weight_file(self.weights), str(self.weights))

    def load_encoder(self, state: Mapping[str, torch.Tensor], source: str) -> None:
        """Start the encoder from a ResNet-34 state dict (torchvision's names; a first kernel
        of other input channels is spread over this one's, :func:`load_resnet_weights`)."""
        load_resnet_weights(self.encoder, state, source)

    def forward(
        self, x: torch.Tensor, t: torch.Tensor, cond: Condition | None = None
    ) -> torch.Tensor:
        if tuple(x.shape[1:]) != self.shape:
            raise ValueError(
                f"ResNetUNet was built for latents {self.shape}, got x of shape {tuple(x.shape)}"
            )
        if (self.cond_dim and (cond is None or cond.pooled is None)) or (
            self.concat_channels and (cond is None or cond.concat is None)
        ):
            raise ValueError("this ResNetUNet reads the condition's pooled and concat fields")
        inputs = x if not self.concat_channels else torch.cat([x, cond.concat], dim=1)
        *features, bottom = self.encoder(inputs)  # H/2 .. H/16, and H/32
        skips = [self.input_skip(inputs), *features]  # popped from the end: H/16 first
        t_emb = self.time(t)
        c_emb = None if self.film is None else self.film(cond.pooled)
        view = (len(x), -1, 1, 1)
        scale = 0 if c_emb is None else self.bottleneck_scale(F.silu(c_emb)).view(view)
        h = bottom * (1 + scale) + self.bottleneck_shift(F.silu(t_emb)).view(view)
        for level in self.up:
            h = F.interpolate(h, scale_factor=2.0, mode="nearest")
            h = level(torch.cat([h, skips.pop()], dim=1), t_emb, c_emb, cond)
        return self.conv_out(F.silu(self.norm_out(h)))
