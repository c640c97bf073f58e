"""Volumetric IoU of occupancy grids (the seed's IoU_mesh, Occupancy Networks' IoU)."""

from __future__ import annotations

import torch
from torchmetrics import Metric

from zoo.registry import METRICS


@METRICS.register("occupancy_iou")
class OccupancyIoU(Metric):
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
    is_differentiable = False
    full_state_update = False

    def __init__(self, threshold: float = 0.5, **kwargs) -> None:
        super().__init__(**kwargs)
        self.threshold = threshold
        self.add_state("iou_sum", torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def _binary(self, grid: torch.Tensor) -> torch.Tensor:
        return grid if grid.dtype == torch.bool else grid >= self.threshold

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        if preds.shape != target.shape:
            raise ValueError(
                f"OccupancyIoU: preds {tuple(preds.shape)} and target {tuple(target.shape)} "
                "must have the same shape (B, R, R, R)"
            )
        p = self._binary(preds).flatten(1)
        t = self._binary(target).flatten(1)
        inter = (p & t).sum(dim=1).double()
        union = (p | t).sum(dim=1).double()
        iou = torch.where(union > 0, inter / union.clamp(min=1), torch.ones_like(union))
        self.iou_sum += iou.sum()
        self.count += iou.numel()

    def compute(self) -> torch.Tensor:
        return (self.iou_sum / self.count.clamp(min=1)).float()
