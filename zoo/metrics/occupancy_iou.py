"""Volumetric IoU of occupancy grids (the paper's IoU_mesh, Occupancy Networks' IoU)."""

from __future__ import annotations

import torch

from zoo.metrics.grid_metric import PerShapeGridMetric
from zoo.registry import METRICS


@METRICS.register("occupancy_iou")
class OccupancyIoU(PerShapeGridMetric):
    """Intersection over union of two occupancy grids, per shape, averaged over shapes.

    ``update(preds, target)`` takes grids ``(B, R, R, R)`` (or any ``(B, ...)``): bool, or
    probabilities thresholded at ``threshold`` (occupied where ``p >= threshold``). A shape whose
    union is empty (both grids empty) counts as IoU 1.

    Args:
        threshold: probability at and above which a voxel is occupied.

    Example:
        >>> metric = OccupancyIoU()
        >>> metric.update(torch.tensor([[1.0, 0.9, 0.1, 0.0]]), torch.tensor([[1, 0, 0, 0]]).bool())
        >>> metric.compute()
        tensor(0.5000)
    """

    higher_is_better = True
    cubic = False

    def per_shape(self, preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        p, t = preds.flatten(1), target.flatten(1)
        inter = (p & t).sum(dim=1).double()
        union = (p | t).sum(dim=1).double()
        return torch.where(union > 0, inter / union.clamp(min=1), torch.ones_like(union))
