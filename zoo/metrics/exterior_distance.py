"""Exterior distance-field error of occupancy grids (the paper's extDF)."""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy import ndimage

from zoo.metrics.grid_metric import PerShapeGridMetric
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
class ExteriorDistanceFieldError(PerShapeGridMetric):
    """Mean absolute difference of the exterior distance fields of two grids, averaged over shapes.

    The paper's extDF (Sec. III-E): it compares the free space around two shapes and ignores how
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

    def per_shape(self, preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        errors = [
            np.abs(exterior_distance_field(p) - exterior_distance_field(t)).mean()
            for p, t in zip(preds.cpu().numpy(), target.cpu().numpy(), strict=True)
        ]
        return torch.tensor(errors, dtype=torch.float64)
