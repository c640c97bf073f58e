"""Fingertips by a linear map: ``conditioner/linear_fingertips``.

Seed Table III rows "cond: fingertips" and "cond: fingertips+normals" (Sec. III-D: the point
count is fixed, so the positions, and optionally the orientations, map linearly to the
condition).
"""

from __future__ import annotations

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.grasp_points import N_FINGERTIP_POINTS, grasp_points, point_keys
from zoo.registry import CONDITIONERS


@CONDITIONERS.register("linear_fingertips")
class LinearFingertipEncoder(Conditioner):
    """One linear layer on the flattened 5 points (4 fingertips then the hand base).

    The input is ``xyz.flatten()`` (15 numbers) followed, with ``normals``, by
    ``directions.flatten()`` (15 more: the 4 pad directions then the palm normal), per grasp.

    Args:
        normals: append the orientations (pad directions and palm normal).
        cond_dim: size of the condition.

    Shapes:
        ``forward(batch) -> Condition(pooled (B, cond_dim))``; ``linear.weight (cond_dim, 15 or 30)``.

    Example:
        >>> enc = LinearFingertipEncoder(normals=False, cond_dim=16)
        >>> enc({"fingertips": torch.rand(2, 4, 3) - 0.5,
        ...      "base_pose": torch.eye(4).repeat(2, 1, 1)}).pooled.shape
        torch.Size([2, 16])
    """

    def __init__(self, normals: bool = False, cond_dim: int = 128) -> None:
        super().__init__()
        self.batch_keys = point_keys("fingertips", normals)
        self.normals = normals
        self.cond_dim = cond_dim
        self.sizes = ConditionSizes(pooled=cond_dim)
        self.linear = nn.Linear(N_FINGERTIP_POINTS * 3 * (2 if normals else 1), cond_dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        xyz, directions, _ = grasp_points(batch, "fingertips", self.normals)
        parts = [xyz.flatten(1)] if directions is None else [xyz.flatten(1), directions.flatten(1)]
        return Condition(pooled=self.linear(torch.cat(parts, dim=-1)))
