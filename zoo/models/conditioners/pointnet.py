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
from zoo.models.conditioners.grasp_points import (
    FREE_KEYS,
    grasp_points,
    point_keys,
    with_free_space,
)
from zoo.models.vae import mlp
from zoo.registry import CONDITIONERS


@CONDITIONERS.register("pointnet")
class PointNetEncoder(Conditioner):
    """Shared per-point MLP, max-pool over the valid points, linear map to the condition.

    Each point is ``xyz`` (3 numbers) or, with ``normals``, ``xyz ⊕ direction`` (6 numbers).
    With ``free_space``, the batch's free-space points (``free_points (B, F, 3)``, ``free_mask
    (B, F)``: where the fingers swept without touching) join the contacts in the pool, with a
    zero direction, and every point gets a flag: 0 for a measured point, 1 for free space.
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
        free_space: pool the free-space points too (the data needs ``free_points > 0``).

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
        free_space: bool = False,
    ) -> None:
        super().__init__()
        self.batch_keys = point_keys(points, normals)  # checks points
        if free_space:
            self.batch_keys = (*self.batch_keys, *FREE_KEYS)
        if layers < 1:
            raise ValueError(f"layers must be >= 1, got {layers}")
        self.points = points
        self.normals = normals
        self.free_space = free_space
        self.cond_dim = cond_dim
        self.sizes = ConditionSizes(pooled=cond_dim)
        self.point_mlp = mlp((6 if normals else 3) + int(free_space), hidden, layers)
        self.out = nn.Linear(hidden, cond_dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        xyz, directions, mask = grasp_points(batch, self.points, self.normals)
        x = xyz if directions is None else torch.cat([xyz, directions], dim=-1)
        if self.free_space:
            x, mask = with_free_space(batch, x, mask)
        # only the valid points go through the MLP (a union of touches is mostly padding)
        valid = self.point_mlp(x[mask])  # (n_valid, hidden)
        features = valid.new_full((*mask.shape, valid.shape[-1]), float("-inf"))
        features = features.index_put((*torch.nonzero(mask, as_tuple=True),), valid)
        pooled = features.amax(dim=1)
        pooled = torch.where(mask.any(dim=1, keepdim=True), pooled, torch.zeros_like(pooled))
        return Condition(pooled=self.out(pooled))
