"""Ray visibility error of occupancy grids (the paper's RayV)."""

from __future__ import annotations

import torch

from zoo.metrics.grid_metric import PerShapeGridMetric
from zoo.registry import METRICS


def ray_lengths(occupied: torch.Tensor) -> torch.Tensor:
    """Free lengths of the ``6 R^2`` axis-aligned rays into bool grids ``(B, R, R, R)``.

    For each grid axis and both directions, a ray starts at every boundary pixel of the face and
    runs into the box; its length is the number of empty voxels before the first occupied one,
    divided by ``R`` (1.0 when it hits nothing). Returns ``(B, 6 R^2)``, ordered +x, -x, +y, -y,
    +z, -z.
    """
    r = occupied.shape[-1]
    lengths = []
    for dim in (1, 2, 3):
        for grid in (occupied, occupied.flip(dim)):
            hit = grid.any(dim)
            first = grid.to(torch.uint8).argmax(dim)  # the first occupied voxel along the ray
            free = torch.where(hit, first, torch.full_like(first, r))
            lengths.append(free.flatten(1))
    return torch.cat(lengths, dim=1).double() / r


@METRICS.register("ray_visibility_error")
class RayVisibilityError(PerShapeGridMetric):
    """Mean absolute difference of axis-aligned ray lengths into two grids, averaged over shapes.

    The paper's RayV (Sec. III-E): it mimics collision anticipation by casting rays from the box
    surfaces until they hit an occupied voxel. Grids are indexed ``[x, y, z]``. From every
    boundary pixel of the 6 faces a ray runs along the grid axis into the box (from the face
    ``x = 0`` along +x, from ``x = R - 1`` along -x, likewise for y and z: ``6 R^2`` rays). Its
    length is the number of empty voxels before the first occupied one divided by ``R`` (units of
    the side; 1.0 when the ray hits nothing). The error of a shape is ``mean over the 6 R^2 rays
    of |L_pred - L_target|``.

    ``update(preds, target)`` takes grids ``(B, R, R, R)``: bool, or probabilities thresholded at
    ``threshold`` (occupied where ``p >= threshold``).

    Args:
        threshold: probability at and above which a voxel is occupied.

    Example:
        >>> preds = torch.zeros(1, 2, 2, 2)
        >>> preds[0, 0, 0, 0] = 1.0
        >>> metric = RayVisibilityError()
        >>> metric.update(preds, torch.zeros(1, 2, 2, 2, dtype=torch.bool))
        >>> metric.compute()
        tensor(0.1875)
    """

    higher_is_better = False

    def per_shape(self, preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        return (ray_lengths(preds) - ray_lengths(target)).abs().mean(dim=1)
