"""Depth + normal views by a small CNN: ``conditioner/image``.

Voxel LDM encodes images with DINOv2; offline, this is the default: each chosen view
(:mod:`zoo.systems.voxel_ldm.views`, 4 channels) through one shared strided CNN to a grid of tokens,
with a learned position for every token of every view, trained with the denoiser.
``image_dinov2`` (:mod:`.pretrained`) is the paper's frozen DINOv2.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.registry import CONDITIONERS

VIEW_CHANNELS = 4


def chosen_views(views: torch.Tensor, chosen: Sequence[int], key: str) -> torch.Tensor:
    """The views ``(B, V', 4, H, W)`` of ``chosen`` from ``views (B, V, 4, H, W)``.

    Raises:
        ValueError: another shape, or a chosen view the batch does not have.
    """
    if views.dim() != 5 or views.shape[2] != VIEW_CHANNELS:
        raise ValueError(
            f"batch[{key!r}] must be (B, V, 4, H, W) depth+normal views, got {tuple(views.shape)}"
        )
    if max(chosen) >= views.shape[1]:
        raise ValueError(
            f"conditioner views {list(chosen)} but the batch has {views.shape[1]} views a shape: "
            f"choose views below {views.shape[1]}"
        )
    return views[:, list(chosen)].float()


def check_views(views: Sequence[int]) -> tuple[int, ...]:
    """``views`` as a tuple, refused when empty, negative or repeated."""
    chosen = tuple(int(v) for v in views)
    if not chosen or min(chosen) < 0 or len(set(chosen)) != len(chosen):
        raise ValueError(f"conditioner views must be distinct view indices >= 0, got {views}")
    return chosen


@CONDITIONERS.register("image")
class ViewCNN(Conditioner):
    """A strided CNN shared by the chosen views; its output pixels are the tokens.

    Args:
        dim: the token width.
        channels: the widths of the stride-2 convolutions before the last (which gives
            ``dim``); ``len(channels) + 1`` halvings in all.
        views: which of the data's views to read (``[0]``: one image, as in the pre-grasp paper;
            ``[0, 1, 2, 3]``: all four).
        image_size: the views' side in pixels (the data's 64).
        key: the batch key of the views.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, dim), tokens (B, V' * s * s, dim))`` from
        ``batch[key] (B, V, 4, H, W)`` float, ``s = image_size / 2 ** (len(channels) + 1)``.

    Example:
        >>> enc = ViewCNN(dim=16, channels=[8], views=[0, 2], image_size=16)
        >>> cond = enc({"views": torch.zeros(3, 4, 4, 16, 16)})
        >>> cond.tokens.shape, cond.pooled.shape
        (torch.Size([3, 32, 16]), torch.Size([3, 16]))
    """

    def __init__(
        self,
        dim: int = 64,
        channels: Sequence[int] = (32, 64),
        views: Sequence[int] = (0,),
        image_size: int = 64,
        key: str = "views",
    ) -> None:
        super().__init__()
        self.views = check_views(views)
        widths = [VIEW_CHANNELS, *(int(c) for c in channels), dim]
        side = image_size // 2 ** (len(widths) - 1)
        if dim < 1 or min(widths) < 1 or side < 1 or image_size % 2 ** (len(widths) - 1):
            raise ValueError(
                f"conditioner image: image_size {image_size} must divide by 2^{len(widths) - 1} "
                f"(one halving per entry of channels, plus one), with dim and channels >= 1"
            )
        layers: list[nn.Module] = []
        for i, (c_in, c_out) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            layers.append(nn.Conv2d(c_in, c_out, 3, stride=2, padding=1))
            if i < len(widths) - 2:
                layers += [nn.GroupNorm(min(8, c_out), c_out), nn.SiLU()]
        self.net = nn.Sequential(*layers)
        self.image_size = image_size
        self.key = key
        self.batch_keys = (key,)
        self.sizes = ConditionSizes(pooled=dim, tokens=dim)
        self.position = nn.Parameter(torch.randn(len(self.views) * side * side, dim) * 0.02)
        self.norm = nn.LayerNorm(dim)
        self.pool = nn.Linear(dim, dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        views = chosen_views(batch[self.key], self.views, self.key)
        b, v, c, h, w = views.shape
        if (h, w) != (self.image_size, self.image_size):
            raise ValueError(
                f"views of {h}x{w} pixels but conditioner image_size is {self.image_size}: set "
                f"image_size to {h}"
            )
        features = self.net(views.reshape(b * v, c, h, w))  # (B V, dim, s, s)
        tokens = features.flatten(2).transpose(1, 2).reshape(b, -1, features.shape[1])
        tokens = self.norm(tokens + self.position)
        return Condition(pooled=self.pool(tokens.mean(1)), tokens=tokens)
