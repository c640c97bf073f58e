"""The common part of metrics that compare occupancy grids shape by shape."""

from __future__ import annotations

import torch
from torchmetrics import Metric


class PerShapeGridMetric(Metric):
    """Base class: a value per shape from two occupancy grids, averaged over shapes.

    ``update(preds, target)`` takes grids ``(B, R, R, R)``, bool or probabilities thresholded at
    ``threshold`` (occupied where ``p >= threshold``), checks their shapes and adds
    :meth:`per_shape` of the binarised pair to a sum and a count (summed across processes).

    Args:
        threshold: probability at and above which a voxel is occupied.
        cubic: require ``(B, R, R, R)`` grids (else any ``(B, ...)`` of equal shapes).
    """

    is_differentiable = False
    full_state_update = False
    cubic = True

    def __init__(self, threshold: float = 0.5, **kwargs) -> None:
        super().__init__(**kwargs)
        self.threshold = threshold
        self.add_state("total", torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def binary(self, grid: torch.Tensor) -> torch.Tensor:
        """``grid`` as bool: itself, or ``grid >= threshold``."""
        return grid if grid.dtype == torch.bool else grid >= self.threshold

    def per_shape(self, preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The metric of each shape, ``(B,)``, from bool grids."""
        raise NotImplementedError

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        cubic = preds.ndim == 4 and len(set(preds.shape[1:])) == 1
        if preds.shape != target.shape or (self.cubic and not cubic):
            layout = (
                "cubic grids of the same shape (B, R, R, R)"
                if self.cubic
                else "the same shape (B, ...)"
            )
            raise ValueError(
                f"{type(self).__name__}: preds {tuple(preds.shape)} and target "
                f"{tuple(target.shape)} must be {layout}"
            )
        values = self.per_shape(self.binary(preds), self.binary(target))
        self.total += values.double().sum().to(self.total.device)
        self.count += values.numel()

    def compute(self) -> torch.Tensor:
        return (self.total / self.count.clamp(min=1)).float()
