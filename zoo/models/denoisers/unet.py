"""One UNet for 2D and 3D latents, ``denoiser/unet``: the pre-grasp paper's voxel denoiser and the
visual-prediction paper's video frames.

After OpenAI's guided-diffusion ``unet.py`` (Dhariwal and Nichol 2021), written for zoo: one
``conv_nd`` for both dimensionalities, residual blocks that take the time embedding as a scale
and shift of their normalised features, self-attention at chosen levels, cross-attention to the
condition's tokens (with their mask), FiLM from the condition's pooled vector, the condition's
``concat`` channels stacked on the input, and a zero-initialised output.

Levels count resolutions from the input's (level 0) down: level ``i`` has
``channels * channel_mult[i]`` channels at ``1 / 2**i`` of the input's size.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

from zoo.models.attention import SpatialCrossAttention, SpatialSelfAttention, _groups
from zoo.models.condition import Condition
from zoo.models.denoisers.base import Denoiser, zero_init
from zoo.models.time_embedding import SinusoidalTimeEmbedding
from zoo.registry import DENOISERS

Embedding = Literal["scale_shift", "multiplicative"]


def conv_nd(dims: int, *args, **kwargs) -> nn.Module:
    """``nn.Conv2d`` or ``nn.Conv3d``."""
    if dims not in (2, 3):
        raise ValueError(f"dims must be 2 or 3, got {dims}")
    return (nn.Conv2d if dims == 2 else nn.Conv3d)(*args, **kwargs)


def embedding_mlps(
    time_dim: int, emb_dim: int, cond_dim: int
) -> tuple[nn.Module, nn.Module | None]:
    """The UNets' embeddings: ``t (B,) -> (B, emb_dim)`` through sinusoidal features and an MLP,
    and the pooled condition ``(B, cond_dim) -> (B, emb_dim)`` through an MLP (FiLM's input;
    ``None`` when ``cond_dim`` is 0)."""
    time = nn.Sequential(
        SinusoidalTimeEmbedding(time_dim),
        nn.Linear(time_dim, emb_dim),
        nn.SiLU(),
        nn.Linear(emb_dim, emb_dim),
    )
    film = (
        nn.Sequential(nn.Linear(cond_dim, emb_dim), nn.SiLU(), nn.Linear(emb_dim, emb_dim))
        if cond_dim
        else None
    )
    return time, film


class ResBlock(nn.Module):
    """``skip(h) + conv(drop(act(mod(norm(conv(act(norm(h))))))))`` with the modulation
    ``mod`` of the embedding:

    - ``scale_shift`` (guided-diffusion): ``norm(y) * (1 + s) + b``, ``(s, b) = Linear(emb)``,
      where ``emb`` sums the time embedding and the pooled condition's (FiLM);
    - ``multiplicative`` (world model): ``h' = FC(a) * norm(y) + FC(t)``, the condition ``a``
      scaling and the time ``t`` shifting (the scale is ``1 + FC(a)``, zero-initialised).

    The second convolution is zero-initialised: the block starts as its skip path.
    """

    def __init__(
        self, dims: int, c_in: int, c_out: int, emb_dim: int, embedding: Embedding, dropout: float
    ) -> None:
        super().__init__()
        self.embedding = embedding
        self.norm1 = nn.GroupNorm(_groups(c_in), c_in)
        self.conv1 = conv_nd(dims, c_in, c_out, 3, padding=1)
        self.norm2 = nn.GroupNorm(_groups(c_out), c_out)
        if embedding == "scale_shift":
            self.modulation = zero_init(nn.Linear(emb_dim, 2 * c_out))
        else:
            self.scale = zero_init(nn.Linear(emb_dim, c_out))
            self.shift = nn.Linear(emb_dim, c_out)
        self.drop = nn.Dropout(dropout)
        self.conv2 = zero_init(conv_nd(dims, c_out, c_out, 3, padding=1))
        self.skip = conv_nd(dims, c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(
        self, h: torch.Tensor, t_emb: torch.Tensor, c_emb: torch.Tensor | None
    ) -> torch.Tensor:
        y = self.conv1(F.silu(self.norm1(h)))
        y = self.norm2(y)
        extra = [1] * (y.dim() - 2)
        if self.embedding == "scale_shift":
            emb = t_emb if c_emb is None else t_emb + c_emb
            scale, shift = self.modulation(F.silu(emb)).view(len(y), -1, *extra).chunk(2, dim=1)
        else:
            shift = self.shift(F.silu(t_emb)).view(len(y), -1, *extra)
            scale = 0 if c_emb is None else self.scale(F.silu(c_emb)).view(len(y), -1, *extra)
        y = y * (1 + scale) + shift
        return self.skip(h) + self.conv2(self.drop(F.silu(y)))


class Level(nn.Module):
    """The blocks of one resolution: residual blocks, each followed by self-attention and
    cross-attention where the level has them."""

    def __init__(
        self,
        dims: int,
        c_in: int,
        c_out: int,
        n_blocks: int,
        emb_dim: int,
        embedding: Embedding,
        dropout: float,
        attention: bool,
        heads: int,
        token_dim: int,
    ) -> None:
        super().__init__()
        self.res = nn.ModuleList(
            ResBlock(dims, c_in if i == 0 else c_out, c_out, emb_dim, embedding, dropout)
            for i in range(n_blocks)
        )
        self.self_attn = nn.ModuleList(
            SpatialSelfAttention(c_out, heads) if attention else nn.Identity()
            for _ in range(n_blocks)
        )
        use_cross = attention and token_dim > 0
        self.cross_attn = nn.ModuleList(
            SpatialCrossAttention(c_out, token_dim, heads) if use_cross else nn.Identity()
            for _ in range(n_blocks)
        )

    def forward(
        self,
        h: torch.Tensor,
        t_emb: torch.Tensor,
        c_emb: torch.Tensor | None,
        cond: Condition | None,
    ) -> torch.Tensor:
        for res, attn, cross in zip(self.res, self.self_attn, self.cross_attn, strict=True):
            h = attn(res(h, t_emb, c_emb))
            if isinstance(cross, SpatialCrossAttention):
                h = cross(h, cond.tokens, cond.mask)
        return h


@DENOISERS.register("unet")
class UNet(Denoiser):
    """UNet denoiser of 2D ``(C, H, W)`` or 3D ``(C, D, H, W)`` latents (module docstring).

    Args:
        shape: the latent's shape ``(C, *spatial)`` (supplied by the task).
        dims: 2 or 3; ``None``: from ``shape``. A recipe may write it, and then it must agree.
        channels: channels of level 0.
        channel_mult: each level's channels as multiples of ``channels``; its length is the
            number of levels (each further level halves the spatial size, which must divide).
        blocks: residual blocks per level, on the way down and on the way up.
        attention_levels: levels with self-attention (and cross-attention to tokens).
        heads: attention heads (they divide every attended level's channels).
        embedding: ``scale_shift`` or the visual-prediction paper's ``multiplicative``
        (:class:`ResBlock`). time_dim: width of the sinusoidal time features; the embedding is ``4 *
        channels``. dropout: dropout in the residual blocks. cond_dim: width of the condition's
        pooled vector, FiLM (supplied; 0: none). token_dim: width of the condition's tokens,
        cross-attention (supplied; 0: none). concat_channels: channels of the condition's
        ``concat``, stacked on the input
            (supplied; 0: none).

    Shapes: ``x (B, C, *spatial)``, ``t (B,)`` in [0, 1] -> ``(B, C, *spatial)``.

    Example:
        >>> net = UNet(shape=(4, 8, 8, 8), channels=16, channel_mult=(1, 2), attention_levels=(1,))
        >>> net(torch.randn(2, 4, 8, 8, 8), torch.rand(2)).shape
        torch.Size([2, 4, 8, 8, 8])
    """

    def __init__(
        self,
        shape: Sequence[int],
        dims: int | None = None,
        channels: int = 32,
        channel_mult: Sequence[int] = (1, 2),
        blocks: int = 1,
        attention_levels: Sequence[int] = (1,),
        heads: int = 4,
        embedding: Embedding = "scale_shift",
        time_dim: int = 64,
        dropout: float = 0.0,
        cond_dim: int = 0,
        token_dim: int = 0,
        concat_channels: int = 0,
    ) -> None:
        super().__init__()
        shape = tuple(int(s) for s in shape)
        spatial = shape[1:]
        if dims is None:
            dims = len(spatial)
        if dims not in (2, 3) or len(spatial) != dims:
            raise ValueError(
                f"denoiser/unet takes 2D (C, H, W) or 3D (C, D, H, W) latents; the latent is "
                f"{shape} and dims={dims}"
            )
        levels = len(channel_mult)
        if levels < 1 or blocks < 1 or channels < 1:
            raise ValueError("channel_mult needs a level, and blocks and channels must be >= 1")
        if any(s % 2 ** (levels - 1) for s in spatial):
            raise ValueError(
                f"{levels} levels halve the size {levels - 1} times: 2**{levels - 1} must divide "
                f"the latent's spatial size {spatial}; use fewer levels in channel_mult"
            )
        bad = [i for i in attention_levels if not 0 <= i < levels]
        if bad:
            raise ValueError(f"attention_levels {bad} are not levels 0..{levels - 1}")
        if embedding not in ("scale_shift", "multiplicative"):
            raise ValueError(
                f"embedding must be 'scale_shift' or 'multiplicative', got {embedding!r}"
            )
        self.shape = shape
        self.dims = dims
        self.cond_dim = cond_dim
        self.token_dim = token_dim
        self.concat_channels = concat_channels
        emb_dim = 4 * channels
        self.time, self.film = embedding_mlps(time_dim, emb_dim, cond_dim)
        widths = [channels * m for m in channel_mult]
        self.conv_in = conv_nd(dims, shape[0] + concat_channels, widths[0], 3, padding=1)
        common = {"emb_dim": emb_dim, "embedding": embedding, "dropout": dropout, "heads": heads}
        self.down = nn.ModuleList()
        self.downsample = nn.ModuleList()
        width = widths[0]
        for i, w in enumerate(widths):
            attend = i in attention_levels
            self.down.append(
                Level(dims, width, w, blocks, attention=attend, token_dim=token_dim, **common)
            )
            width = w
            if i < levels - 1:
                self.downsample.append(conv_nd(dims, w, w, 3, stride=2, padding=1))
        self.middle = Level(dims, width, width, 1, attention=True, token_dim=token_dim, **common)
        self.up = nn.ModuleList()
        self.upsample = nn.ModuleList()
        for i in reversed(range(levels)):
            w = widths[i]
            attend = i in attention_levels
            self.up.append(
                Level(dims, width + w, w, blocks, attention=attend, token_dim=token_dim, **common)
            )
            width = w
            if i > 0:
                self.upsample.append(conv_nd(dims, w, widths[i - 1], 3, padding=1))
                width = widths[i - 1]
        self.norm_out = nn.GroupNorm(_groups(width), width)
        self.conv_out = zero_init(conv_nd(dims, width, shape[0], 3, padding=1))

    def forward(
        self, x: torch.Tensor, t: torch.Tensor, cond: Condition | None = None
    ) -> torch.Tensor:
        if tuple(x.shape[1:]) != self.shape:
            raise ValueError(
                f"UNet was built for latents {self.shape}, got x of shape {tuple(x.shape)}"
            )
        cond = self._checked(cond)
        t_emb = self.time(t)
        c_emb = None if self.film is None else self.film(cond.pooled)
        h = x if not self.concat_channels else torch.cat([x, cond.concat], dim=1)
        h = self.conv_in(h)
        skips = []
        for i, level in enumerate(self.down):
            h = level(h, t_emb, c_emb, cond)
            skips.append(h)
            if i < len(self.downsample):
                h = self.downsample[i](h)
        h = self.middle(h, t_emb, c_emb, cond)
        for i, level in enumerate(self.up):
            h = level(torch.cat([h, skips.pop()], dim=1), t_emb, c_emb, cond)
            if i < len(self.upsample):
                h = self.upsample[i](F.interpolate(h, scale_factor=2.0, mode="nearest"))
        return self.conv_out(F.silu(self.norm_out(h)))

    def _checked(self, cond: Condition | None) -> Condition | None:
        """The condition, checked for the fields this UNet was built to read."""
        wanted = {
            "pooled": self.cond_dim,
            "tokens": self.token_dim,
            "concat": self.concat_channels,
        }
        missing = [f for f, n in wanted.items() if n and (cond is None or getattr(cond, f) is None)]
        if missing:
            raise ValueError(
                f"this UNet reads the condition's {', '.join(missing)}: pass a Condition with them"
            )
        return cond
