"""A PointNet-style encoder of grasp points trained with the flow model: ``conditioner/pointnet``.

Seed Table III rows "cond: contacts (PointNet)", "cond: contacts+normals (PointNet)",
"cond: fingertips (PointNet)" and "cond: fingertips+normals (PointNet)" (Sec. III-D: points and
their normals concatenated to 6 numbers per point before extracting features).
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.conditioners.grasp_points import grasp_points, point_keys
from zoo.models.vae import mlp
from zoo.registry import CONDITIONERS


@CONDITIONERS.register("pointnet")
class PointNetEncoder(Conditioner):
    """Shared per-point MLP, max-pool over the valid points, linear map to the condition.

    Each point is ``xyz`` (3 numbers) or, with ``normals``, ``xyz ⊕ direction`` (6 numbers).
    Padded contact slots are left out of the pool, so they do not affect the result; a grasp
    with no valid point pools to zeros (a defined, finite condition). The output does not
    depend on the order of the points.

    Args:
        points: ``"contacts"`` (the K contacts) or ``"fingertips"`` (4 fingertips + hand base).
        normals: append the directions: the contact normals, or for fingertips the
            orientations (the 4 pad directions and the palm normal).
        cond_dim: size of the condition.
        hidden: width of the per-point MLP.
        layers: hidden layers of the per-point MLP (>= 1).

    Shapes:
        ``forward(batch) -> Condition(pooled (B, cond_dim))``.

    Example:
        >>> enc = PointNetEncoder("contacts", cond_dim=16, hidden=32, layers=2)
        >>> enc({"contacts": torch.rand(2, 6, 3) - 0.5,
        ...      "contact_mask": torch.ones(2, 6, dtype=torch.bool)}).pooled.shape
        torch.Size([2, 16])
    """

    def __init__(
        self,
        points: Literal["contacts", "fingertips"] = "contacts",
        normals: bool = False,
        cond_dim: int = 128,
        hidden: int = 128,
        layers: int = 3,
    ) -> None:
        super().__init__()
        self.batch_keys = point_keys(points, normals)  # checks points
        if layers < 1:
            raise ValueError(f"layers must be >= 1, got {layers}")
        self.points = points
        self.normals = normals
        self.cond_dim = cond_dim
        self.sizes = ConditionSizes(pooled=cond_dim)
        self.point_mlp = mlp(6 if normals else 3, hidden, layers)
        self.out = nn.Linear(hidden, cond_dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        xyz, directions, mask = grasp_points(batch, self.points, self.normals)
        x = xyz if directions is None else torch.cat([xyz, directions], dim=-1)
        features = self.point_mlp(x)  # (B, P, hidden)
        features = features.masked_fill(~mask[..., None], float("-inf"))
        pooled = features.amax(dim=1)
        pooled = torch.where(mask.any(dim=1, keepdim=True), pooled, torch.zeros_like(pooled))
        return Condition(pooled=self.out(pooled))
