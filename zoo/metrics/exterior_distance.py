"""Exterior distance-field error of occupancy grids (the seed's extDF)."""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy import ndimage
from torchmetrics import Metric

from zoo.registry import METRICS

EMPTY_DISTANCE = math.sqrt(3.0)


def exterior_distance_field(occupied: np.ndarray) -> np.ndarray:
    """Distance of every voxel of a cubic bool grid to the nearest occupied voxel, in sides.

    Enclosed cavities are filled first (``scipy.ndimage.binary_fill_holes``, background connected
    through faces), so the field is 0 on and inside the shape. Distances are between voxel
    centres, divided by the resolution ``R``. An empty grid gives ``sqrt(3)`` everywhere.
    """
    if not occupied.any():
        return np.full(occupied.shape, EMPTY_DISTANCE)
    filled = ndimage.binary_fill_holes(occupied)
    return ndimage.distance_transform_edt(~filled) / occupied.shape[0]


@METRICS.register("exterior_distance_field_error")
class ExteriorDistanceFieldError(Metric):
    """Mean absolute difference of the exterior distance fields of two grids, averaged over shapes.

    The seed's extDF (Sec. III-E): it compares the free space around two shapes and ignores how
    their interiors are filled. Per grid, enclosed cavities are filled
    (``scipy.ndimage.binary_fill_holes``, background 6-connected), then the Euclidean distance
    transform of the exterior (``scipy.ndimage.distance_transform_edt``) gives every voxel its
    distance to the nearest occupied voxel (0 on and inside the shape), between voxel centres and
    in units of the cube's side (voxel distances divided by ``R``). The error of a shape is
    ``mean over all R^3 voxels of |D_pred - D_target|``.

    A grid with no occupied voxel has the distance field ``sqrt(3)`` (the cube's diagonal, the
    largest possible distance) everywhere, so an empty prediction is penalised by how close the
    target's free space is to its surface; two empty grids give 0.

    ``update(preds, target)`` takes grids ``(B, R, R, R)``: bool, or probabilities thresholded at
    ``threshold`` (occupied where ``p >= threshold``).

    Args:
        threshold: probability at and above which a voxel is occupied.

    Example:
        >>> solid = torch.zeros(1, 5, 5, 5, dtype=torch.bool)
        >>> solid[0, 1:4, 1:4, 1:4] = True
        >>> hollow = solid.clone()
        >>> hollow[0, 2, 2, 2] = False  # an enclosed cavity: filled, so no error
        >>> metric = ExteriorDistanceFieldError()
        >>> metric.update(hollow, solid)
        >>> metric.compute()
        tensor(0.)
        >>> shifted = torch.roll(solid, 1, dims=3)
        >>> metric.update(shifted.float(), solid)  # probabilities work too
        >>> metric.compute()  # mean over the two shapes
        tensor(0.0418)
    """

    higher_is_better = False
    is_differentiable = False
    full_state_update = False

    def __init__(self, threshold: float = 0.5, **kwargs) -> None:
        super().__init__(**kwargs)
        self.threshold = threshold
        self.add_state("error_sum", torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def _binary(self, grid: torch.Tensor) -> np.ndarray:
        occupied = grid if grid.dtype == torch.bool else grid >= self.threshold
        return occupied.detach().cpu().numpy()

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        if preds.shape != target.shape or preds.ndim != 4 or len(set(preds.shape[1:])) != 1:
            raise ValueError(
                f"ExteriorDistanceFieldError: preds {tuple(preds.shape)} and target "
                f"{tuple(target.shape)} must be cubic grids of the same shape (B, R, R, R)"
            )
        for p, t in zip(self._binary(preds), self._binary(target), strict=True):
            diff = np.abs(exterior_distance_field(p) - exterior_distance_field(t))
            self.error_sum += float(diff.mean())
        self.count += preds.shape[0]

    def compute(self) -> torch.Tensor:
        return (self.error_sum / self.count.clamp(min=1)).float()
