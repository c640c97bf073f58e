"""1D UNet denoiser, ``denoiser/unet1d``: the tactile-exploration paper's Table II "1D UNet" row.

The latent vector is read as a 1-channel sequence of length ``D`` (one position per latent
dimension) and denoised by a small convolutional UNet (Ronneberger et al. 2015, with the
residual blocks of Ho et al. 2020).
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.denoisers.base import TimeCondEmbedding, VectorDenoiser, zero_init
from zoo.registry import DENOISERS


class FiLMConvBlock(nn.Module):
    """Residual conv block: ``skip(h) + conv(act(FiLM(norm(conv(act(norm(h)))), emb)))``.

    GroupNorm, SiLU and kernel-3 convolutions; the embedding scales and shifts the normalised
    features after the first convolution (FiLM, zero-initialised), and the second convolution
    is zero-initialised so the block starts as its skip path.
    """

    def __init__(self, c_in: int, c_out: int, emb_dim: int, groups: int, dropout: float) -> None:
        super().__init__()
        self.norm1 = nn.GroupNorm(groups, c_in)
        self.conv1 = nn.Conv1d(c_in, c_out, 3, padding=1)
        self.film = zero_init(nn.Linear(emb_dim, 2 * c_out))
        self.norm2 = nn.GroupNorm(groups, c_out)
        self.drop = nn.Dropout(dropout)
        self.conv2 = zero_init(nn.Conv1d(c_out, c_out, 3, padding=1))
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, h: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        y = self.conv1(nn.functional.silu(self.norm1(h)))
        scale, shift = self.film(emb)[:, :, None].chunk(2, dim=1)
        y = self.norm2(y) * (1 + scale) + shift
        y = self.conv2(self.drop(nn.functional.silu(y)))
        return self.skip(h) + y


@DENOISERS.register("unet1d")
class UNet1D(VectorDenoiser):
    """Convolutional UNet over the latent dimensions, FiLM-conditioned on time (+ condition).

    ``x (B, D)`` becomes a sequence ``(B, 1, D)``; a stem convolution lifts it to ``channels``,
    a learned position embedding (one vector per latent dimension, ``position: true``) tells
    the convolutions which dimension they look at, and ``levels`` times the sequence goes
    through ``blocks`` residual blocks and is halved by a stride-2 convolution while the
    channels double. Two blocks at the bottom, then each level is upsampled (nearest, then a
    convolution), concatenated with its skip connection and refined by ``blocks`` blocks. A
    zero-initialised convolution maps back to 1 channel, so the initial output is 0. Every
    block is modulated by the embedding of
    :class:`~zoo.models.denoisers.base.TimeCondEmbedding`.

    A ``D`` that is not a multiple of ``2**levels`` is **padded** with zeros on the right to
    the next multiple (``padded_dim``) and the output is cropped back to ``D``: any ``D``
    works.

    Args:
        dim: the latent's number of elements, the sequence length ``D`` (supplied by the
            task).
        cond_dim: width of the condition's pooled vector (supplied by the task; 0: none).
        channels: channels at the first level; level ``i`` has ``channels * 2**i``.
        levels: downsamplings by 2 (0: no down/upsampling).
        time_dim: size of the sinusoidal time embedding.
        blocks: residual blocks per level on each side.
        groups: GroupNorm groups; must divide ``channels``.
        position: add a learned position embedding after the stem.
        dropout: dropout inside the blocks.

    Shapes: ``x (B, *shape)`` with ``dim`` elements (flattened), ``t (B,)``, ``cond`` a
    :class:`~zoo.models.condition.Condition` with ``pooled (B, cond_dim)`` -> ``x``'s shape.

    Example:
        >>> net = UNet1D(dim=7, cond_dim=4, channels=8, levels=2, groups=4)
        >>> net.padded_dim
        8
        >>> net(torch.randn(3, 7), torch.rand(3), torch.randn(3, 4)).shape
        torch.Size([3, 7])
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int = 0,
        channels: int = 64,
        levels: int = 2,
        time_dim: int = 32,
        blocks: int = 1,
        groups: int = 8,
        position: bool = True,
        dropout: float = 0.0,
    ) -> None:
        super().__init__(dim, cond_dim)
        if levels < 0 or blocks < 1:
            raise ValueError(f"UNet1D needs levels >= 0 and blocks >= 1, got {levels}, {blocks}")
        most = max(0, (dim - 1).bit_length())  # halvings until one position is left
        if levels > most:
            raise ValueError(
                f"UNet1D levels={levels} halves {dim} positions below one; use levels <= {most}"
            )
        if groups < 1 or channels % groups:
            raise ValueError(
                f"UNet1D groups={groups} must divide channels={channels}; "
                "choose channels as a multiple of groups"
            )
        self.levels = levels
        step = 2**levels
        self.padded_dim = -(-dim // step) * step
        widths = [channels * 2**i for i in range(levels + 1)]
        emb_dim = 4 * channels
        self.embed = TimeCondEmbedding(emb_dim, cond_dim, time_dim)

        def block(c_in: int, c_out: int) -> FiLMConvBlock:
            return FiLMConvBlock(c_in, c_out, emb_dim, groups, dropout)

        self.stem = nn.Conv1d(1, channels, 3, padding=1)
        self.pos = (
            nn.Parameter(torch.randn(1, channels, self.padded_dim) * 0.02) if position else None
        )
        self.down = nn.ModuleList(
            nn.ModuleList(block(widths[i], widths[i]) for _ in range(blocks)) for i in range(levels)
        )
        self.downsample = nn.ModuleList(
            nn.Conv1d(widths[i], widths[i + 1], 3, stride=2, padding=1) for i in range(levels)
        )
        self.mid = nn.ModuleList(block(widths[-1], widths[-1]) for _ in range(2))
        self.upsample = nn.ModuleList(
            nn.Sequential(
                nn.Upsample(scale_factor=2, mode="nearest"),
                nn.Conv1d(widths[i + 1], widths[i], 3, padding=1),
            )
            for i in range(levels)
        )
        self.up = nn.ModuleList(
            nn.ModuleList(
                block(2 * widths[i] if j == 0 else widths[i], widths[i]) for j in range(blocks)
            )
            for i in range(levels)
        )
        self.out = nn.Sequential(
            nn.GroupNorm(groups, channels),
            nn.SiLU(),
            zero_init(nn.Conv1d(channels, 1, 3, padding=1)),
        )

    def denoise(
        self, x: torch.Tensor, t: torch.Tensor, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        emb = nn.functional.silu(self.embed(t, pooled))
        h = nn.functional.pad(x, (0, self.padded_dim - self.dim))[:, None, :]
        h = self.stem(h)
        if self.pos is not None:
            h = h + self.pos
        skips = []
        for blocks, downsample in zip(self.down, self.downsample, strict=True):
            for blk in blocks:
                h = blk(h, emb)
            skips.append(h)
            h = downsample(h)
        for blk in self.mid:
            h = blk(h, emb)
        for i in reversed(range(self.levels)):
            h = torch.cat([self.upsample[i](h), skips[i]], dim=1)
            for blk in self.up[i]:
                h = blk(h, emb)
        return self.out(h)[:, 0, : self.dim]
