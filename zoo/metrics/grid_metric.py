"""The common part of metrics that compare occupancy grids shape by shape."""

from __future__ import annotations

import torch

from zoo.metrics.vector_sets import VectorSetMetric


class PerShapeGridMetric(VectorSetMetric):
    """Base class: a value per shape from two occupancy grids, averaged over shapes.

    ``update(preds, target)`` takes grids ``(B, R, R, R)``, bool or probabilities thresholded at
    ``threshold`` (occupied where ``p >= threshold``), checks their shapes and adds
    :meth:`per_shape` of the binarised pair to a sum and a count (summed across processes).
    Each shape's value is kept too, with the shape's ``index`` where given: :meth:`values`
    returns them ordered by index (every process's after a sync), for paired comparisons of
    two estimators on the same shapes (:func:`zoo.metrics.paired_bootstrap`).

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
        self.add_set_state("items")

    def binary(self, grid: torch.Tensor) -> torch.Tensor:
        """``grid`` as bool: itself, or ``grid >= threshold``."""
        return grid if grid.dtype == torch.bool else grid >= self.threshold

    def per_shape(self, preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The metric of each shape, ``(B,)``, from bool grids."""
        raise NotImplementedError

    def update(
        self, preds: torch.Tensor, target: torch.Tensor, index: torch.Tensor | None = None
    ) -> None:
        """Add grids ``preds`` and ``target`` ``(B, R, R, R)``; ``index (B,)`` names the shapes
        for :meth:`values` (default: their order of arrival)."""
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
        values = self.per_shape(self.binary(preds), self.binary(target)).double()
        self.total += values.sum().to(self.total.device)
        if index is None:
            index = torch.arange(len(values)) + int(self.count)
        self.count += values.numel()
        self.append_set("items", torch.stack([index.to(values), values], dim=1))

    def values(self) -> torch.Tensor:
        """``(S,)`` float64 every shape's value, ordered by index (call it inside
        ``sync_context()`` for every process's shapes)."""
        items = self.gathered_set("items")
        if items.numel() == 0:
            return torch.zeros(0, dtype=torch.float64, device=self.device)
        return items[torch.argsort(items[:, 0]), 1]

    def compute(self) -> torch.Tensor:
        return (self.total / self.count.clamp(min=1)).float()
