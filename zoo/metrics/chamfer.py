"""Chamfer distance of point sets (the paper's CD_mesh, Occupancy Networks' Chamfer-L1)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torchmetrics import Metric

from zoo.metrics.neighbours import NeighbourMethod, nearest_distances
from zoo.metrics.pairwise import DEFAULT_BLOCK_PAIRS, check_block_pairs
from zoo.registry import METRICS

PointSets = torch.Tensor | Sequence[torch.Tensor]


def _as_list(points: PointSets, name: str) -> list[torch.Tensor]:
    if isinstance(points, torch.Tensor):
        if points.ndim != 3:
            raise ValueError(
                f"ChamferDistance: {name} must be a (B, N, 3) tensor or a list of (N_i, 3) "
                f"tensors, got a tensor of shape {tuple(points.shape)}"
            )
        points = list(points)
    out = []
    for i, p in enumerate(points):
        p = torch.as_tensor(p)
        if p.ndim != 2:
            raise ValueError(
                f"ChamferDistance: {name}[{i}] must be an (N, 3) point set, got shape "
                f"{tuple(p.shape)}"
            )
        if p.shape[0] == 0:
            raise ValueError(
                f"ChamferDistance: {name}[{i}] is empty; every shape needs at least one point "
                "(drop the shape, or sample points from it first)"
            )
        out.append(p.detach().double())
    return out


def chamfer_l1(
    a: torch.Tensor,
    b: torch.Tensor,
    method: NeighbourMethod = "auto",
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> float:
    """``0.5 * (mean_a min_b |a - b| + mean_b min_a |a - b|)`` of two ``(N, D)`` point sets,
    nearest neighbours by :func:`~zoo.metrics.neighbours.nearest_distances`."""
    d_ab = nearest_distances(a, b, method, block_pairs)
    d_ba = nearest_distances(b, a, method, block_pairs)
    return 0.5 * (float(d_ab.mean()) + float(d_ba.mean()))


@METRICS.register("chamfer_distance")
class ChamferDistance(Metric):
    """Symmetric Chamfer distance of two point sets, per shape, averaged over shapes.

    Convention (Occupancy Networks' Chamfer-L1, Mescheder et al. 2019): Euclidean, **not
    squared**, nearest-neighbour distances; the **mean** over the points of each direction; the
    two directions **averaged**::

        CD(P, Q) = 0.5 * (mean_{p in P} min_{q in Q} |p - q| + mean_{q in Q} min_{p in P} |p - q|)

    Nearest neighbours are exact and never an N x M matrix: KD-trees (``scipy.spatial.cKDTree``,
    queried on every core for many points) in 3-D (:mod:`zoo.metrics.neighbours`).

    ``update(preds, target)`` takes point sets ``(B, N, 3)`` and ``(B, M, 3)``, or lists of length
    ``B`` of ``(N_i, 3)`` and ``(M_i, 3)`` tensors (meshes sampled to ragged counts). A shape with
    no points is an error naming the input.

    Args:
        method: ``"auto"``, ``"kdtree"`` or ``"blocks"`` (:mod:`zoo.metrics.neighbours`); the
            methods agree to the last bit of each distance.
        block_pairs: pairs per block of the ``"blocks"`` method.

    Example:
        >>> metric = ChamferDistance()
        >>> metric.update(torch.tensor([[[0.0, 0.0, 0.0]]]), torch.tensor([[[3.0, 4.0, 0.0]]]))
        >>> metric.compute()
        tensor(5.)
    """

    higher_is_better = False
    is_differentiable = False
    full_state_update = False

    def __init__(
        self,
        method: NeighbourMethod = "auto",
        block_pairs: int = DEFAULT_BLOCK_PAIRS,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.method = method
        self.block_pairs = check_block_pairs(block_pairs, "ChamferDistance")
        self.add_state("cd_sum", torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, preds: PointSets, target: PointSets) -> None:
        p = _as_list(preds, "preds")
        t = _as_list(target, "target")
        if len(p) != len(t):
            raise ValueError(
                f"ChamferDistance: preds has {len(p)} shapes and target {len(t)}; pass one point "
                "set of each per shape"
            )
        for i, (a, b) in enumerate(zip(p, t, strict=True)):
            if a.shape[1] != b.shape[1]:
                raise ValueError(
                    f"ChamferDistance: preds[{i}] has points of dimension {a.shape[1]} and "
                    f"target[{i}] of dimension {b.shape[1]}; they must match"
                )
            self.cd_sum += chamfer_l1(a, b, self.method, self.block_pairs)
        self.count += len(p)

    def compute(self) -> torch.Tensor:
        return (self.cd_sum / self.count.clamp(min=1)).float()
