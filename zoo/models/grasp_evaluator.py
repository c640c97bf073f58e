"""Grasp evaluators (``grasp_evaluator/<name>``): the seen cloud in a candidate's hand frame ->
how likely the grasp is to succeed.

As 6-DOF GraspNet's evaluator (Mousavian et al. 2019), the network sees the object's partial
cloud moved into the candidate gripper's frame, so that one network scores any pose: what lies
between the fingers, next to the palm, behind the pads. Its input is normalised by the gripper:
coordinates are divided by half the opening, so that the open pads sit at ``x = +-1`` whatever
the object's scale. (GraspNet also appends the gripper's own points with a flag; to a PointNet
without local grouping, as this one, they are the same constant points in every item, so they
are left out.)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from zoo.registry import GRASP_EVALUATORS


class GraspEvaluator(nn.Module):
    """``(B, N, 3)`` points in the hand frame, over half the opening -> ``(B,)`` logits of
    success."""

    zoo_kind = "grasp_evaluator"

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError


@GRASP_EVALUATORS.register("pointnet")
class PointNetGraspEvaluator(GraspEvaluator):
    """A PointNet: a shared MLP on every point, a max over points, an MLP to one logit.

    Args:
        point_channels: widths of the shared per-point layers.
        head_channels: widths of the layers after the max.

    Example:
        >>> net = PointNetGraspEvaluator(point_channels=(16, 32), head_channels=(16,))
        >>> net(torch.randn(2, 100, 3)).shape
        torch.Size([2])
    """

    def __init__(
        self,
        point_channels: Sequence[int] = (64, 128, 256),
        head_channels: Sequence[int] = (128, 64),
    ) -> None:
        super().__init__()
        if not point_channels:
            raise ValueError("point_channels needs at least one width")
        layers: list[nn.Module] = []
        width = 3
        for c in point_channels:
            layers += [nn.Linear(width, c), nn.ReLU()]
            width = c
        self.points = nn.Sequential(*layers)
        head: list[nn.Module] = []
        for c in head_channels:
            head += [nn.Linear(width, c), nn.ReLU()]
            width = c
        head.append(nn.Linear(width, 1))
        self.head = nn.Sequential(*head)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        if points.ndim != 3 or points.shape[-1] != 3:
            raise ValueError(f"expected points (B, N, 3), got {tuple(points.shape)}")
        return self.head(self.points(points).amax(dim=1)).squeeze(-1)
