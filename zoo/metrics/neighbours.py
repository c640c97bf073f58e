"""Exact k-nearest-neighbour distances and ball counts: blocks of pairs on torch, or KD-trees.

The two primitives of zoo's neighbour-based metrics:

- :func:`kth_smallest_distance`: for each query its ``k``-th smallest distance to a point set,
  which gives Coverage's and Density's k-NN radii (:func:`knn_radii`) and the Chamfer distance's
  nearest neighbours;
- :func:`count_within`: for each centre the number of points strictly within its radius.

Both are exact: every value is an :func:`~zoo.metrics.pairwise.exact_distances` distance and
every test a strict ``<`` on such distances, so ties (equal distances, repeated samples) fall
as in a brute-force float64 computation. Two methods compute them:

- ``"blocks"``: float32 distances of :class:`~zoo.metrics.pairwise.BlockDistances`, a
  block of ``block_pairs`` pairs at a time on the tensors' device, the few pairs within the
  rounding bound of a decision recomputed exactly. Memory is ``O(block_pairs)`` beyond the
  inputs; time grows as ``N M D``, which matrix products do fast in any dimension.
- ``"kdtree"``: ``scipy.spatial.cKDTree`` on the CPU (queried on every core from 32,768
  queries), its k-th neighbours recomputed exactly and its counts within a relative ``1e-9``
  of a radius recounted exactly. Fast where the dimension is low, slower than blocks
  above about 8, where a tree prunes little (at 10,000 x 10,000: 0.05 s against 0.8 s in 3-D,
  about equal in 8-D, 5.3 s against 0.8 s in 16-D).

``method="auto"`` takes the KD-tree for data of at most :data:`KDTREE_MAX_DIM` dimensions and
blocks otherwise, whatever the device: in low dimensions a tree's ``N log N`` beats the ``N M``
pairs even of a GPU at the sizes where time matters (a million points), and the points' copy to
the CPU is small. ``benchmarks/metrics.py`` measures the crossover.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch
from scipy.spatial import cKDTree

from zoo.metrics.pairwise import (
    DEFAULT_BLOCK_PAIRS,
    BlockDistances,
    block_shape,
    block_slices,
    exact_distances,
    full_precision_matmul,
    slices,
)

NeighbourMethod = Literal["auto", "blocks", "kdtree"]

#: The largest dimension for which ``method="auto"`` takes a KD-tree (on the CPU).
KDTREE_MAX_DIM = 8

# Relative margin around each radius inside which a KD-tree count is rechecked exactly.
_KDTREE_MARGIN = 1e-9
# Neighbours kept per query beyond the k-th, so that a near-tie at the k-th rarely forces an
# exact pass over the whole row.
_EXTRA = 4
# Memory of one exact pass over whole rows, in float64 elements.
_EXACT_ELEMENTS = 2**22


def resolve_method(method: NeighbourMethod, dim: int) -> str:
    """``"blocks"`` or ``"kdtree"``: the method ``method`` stands for in ``dim`` dimensions
    (module docstring)."""
    if method not in ("auto", "blocks", "kdtree"):
        raise ValueError(f"method must be 'auto', 'blocks' or 'kdtree', got {method!r}")
    if method == "auto":
        return "kdtree" if dim <= KDTREE_MAX_DIM else "blocks"
    return method


def kth_smallest_distance(
    queries: torch.Tensor,
    points: torch.Tensor,
    k: int,
    method: NeighbourMethod = "auto",
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> torch.Tensor:
    """For each query its ``k``-th smallest distance to ``points`` (``k = 1``: the nearest).

    Args:
        queries: ``(Q, D)``.
        points: ``(M, D)`` with ``M >= k``; a query that is also a point counts its distance 0.
        k: the rank, from 1.
        method, block_pairs: module docstring.

    Returns:
        ``(Q,)`` float64 on the queries' device.
    """
    if not 1 <= k <= len(points):
        raise ValueError(f"k must be between 1 and the number of points {len(points)}, got {k}")
    if resolve_method(method, points.shape[1]) == "kdtree":
        return _kth_smallest_kdtree(queries, points, k)
    return _kth_smallest_blocks(queries, points, k, block_pairs)


def nearest_distances(
    queries: torch.Tensor,
    points: torch.Tensor,
    method: NeighbourMethod = "auto",
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> torch.Tensor:
    """Each query's distance to its nearest point, ``(Q,)`` float64, for sums and means (the
    Chamfer distance): the KD-tree's own float64 distances are kept rather than recomputed,
    which may differ from :func:`kth_smallest_distance` in the last bit."""
    if resolve_method(method, points.shape[1]) == "kdtree":
        distances, _ = _tree(points).query(_numpy(queries), k=1, workers=_workers(len(queries)))
        return torch.from_numpy(distances).to(queries.device)
    return _kth_smallest_blocks(queries, points, 1, block_pairs)


def knn_radii(
    points: torch.Tensor,
    k: int,
    method: NeighbourMethod = "auto",
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> torch.Tensor:
    """Distance of each point to its ``k``-th nearest other point, ``(M,)`` float64.

    As ``prdc``: the ``k + 1``-th smallest distance, the point itself (at 0) included, so a
    repeated point is a neighbour at distance 0.
    """
    return kth_smallest_distance(points, points, k + 1, method, block_pairs)


def count_within(
    centres: torch.Tensor,
    radii: torch.Tensor,
    points: torch.Tensor,
    method: NeighbourMethod = "auto",
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> torch.Tensor:
    """For each centre ``i`` the number of points strictly within ``radii[i]``.

    Args:
        centres: ``(M, D)``.
        radii: ``(M,)`` float64, as :func:`knn_radii` gives them; a radius of 0 holds nothing.
        points: ``(N, D)``.
        method, block_pairs: module docstring.

    Returns:
        ``(M,)`` int64 on the centres' device.
    """
    if resolve_method(method, points.shape[1]) == "kdtree":
        return _count_within_kdtree(centres, radii, points)
    return _count_within_blocks(centres, radii, points, block_pairs)


# -- blocks ---------------------------------------------------------------------------------------


def _kth_smallest_blocks(
    queries: torch.Tensor, points: torch.Tensor, k: int, block_pairs: int
) -> torch.Tensor:
    """The ``k + 4`` points of smallest float32 lower bound per query, over column blocks, then
    :func:`_kth_from_candidates`: every point left out is at least the last kept lower bound
    away."""
    n_points = len(points)
    keep = min(k + _EXTRA, n_points)
    distances = BlockDistances(queries, points, lower_bounds=True)
    candidates = torch.empty(len(queries), keep, dtype=torch.long, device=queries.device)
    farther = torch.empty(len(queries), dtype=torch.float64, device=queries.device)
    row_count, column_count = block_shape(n_points, block_pairs)
    with full_precision_matmul():
        for rows in slices(len(queries), row_count):
            best_values = best_index = None
            for cols in slices(n_points, column_count):
                block = distances.block(rows, cols)
                values, index = block.topk(min(keep, block.shape[1]), dim=1, largest=False)
                index += cols.start
                if best_values is not None:
                    values = torch.cat([best_values, values], dim=1)
                    index = torch.cat([best_index, index], dim=1)
                    values, order = values.topk(min(keep, values.shape[1]), dim=1, largest=False)
                    index = index.gather(1, order)
                best_values, best_index = values, index
            candidates[rows] = best_index
            farther[rows] = best_values[:, -1].double() / distances.to_block_units(1.0)
    if keep == n_points:  # every point is a candidate
        farther.fill_(torch.inf)
    return _kth_from_candidates(queries, points, candidates, k, farther)


def _kth_from_candidates(
    queries: torch.Tensor,
    points: torch.Tensor,
    candidates: torch.Tensor,
    k: int,
    farther: torch.Tensor,
) -> torch.Tensor:
    """The k-th smallest exact distance of each query, from its ``candidates (Q, C)`` and
    ``farther (Q,)``, a lower bound of the squared distance of every point not among them.

    Where ``farther`` is above the square of the k-th smallest exact distance among the
    candidates, that is the answer; otherwise (a near-tie at the k-th) the query's whole row is
    computed exactly.
    """
    out = _kth_exact_among(queries, points, candidates, k)
    near_tie = farther <= out.square()
    if near_tie.any():
        out[near_tie] = _kth_smallest_exact(queries[near_tie], points, k)
    return out


def _kth_exact_among(
    queries: torch.Tensor, points: torch.Tensor, index: torch.Tensor, k: int
) -> torch.Tensor:
    """``(Q,)`` k-th smallest exact distance of each query to its candidates ``index (Q, C)``,
    queries in chunks of at most :data:`_EXACT_ELEMENTS` coordinates."""
    chunk = max(1, _EXACT_ELEMENTS // (index.shape[1] * points.shape[1]))
    out = torch.empty(len(queries), dtype=torch.float64, device=queries.device)
    for i in range(0, len(queries), chunk):
        candidates = points[index[i : i + chunk]]
        out[i : i + chunk] = (
            exact_distances(queries[i : i + chunk, None], candidates).kthvalue(k, dim=1).values
        )
    return out


def _kth_smallest_exact(queries: torch.Tensor, points: torch.Tensor, k: int) -> torch.Tensor:
    """``(Q,)`` k-th smallest exact distance of each query over all points: each chunk of rows'
    exact distances assembled from chunks of at most :data:`_EXACT_ELEMENTS` coordinates."""
    points = points.double()
    rows = max(1, _EXACT_ELEMENTS // (len(points) * points.shape[1]))
    columns = max(1, _EXACT_ELEMENTS // (rows * points.shape[1]))
    out = torch.empty(len(queries), dtype=torch.float64, device=queries.device)
    row = torch.empty(rows, len(points), dtype=torch.float64, device=queries.device)
    for i in range(0, len(queries), rows):
        q = queries[i : i + rows].double()
        for j in range(0, len(points), columns):
            row[: len(q), j : j + columns] = exact_distances(q[:, None], points[j : j + columns])
        out[i : i + len(q)] = row[: len(q)].kthvalue(k, dim=1).values
    return out


def _count_within_blocks(
    centres: torch.Tensor, radii: torch.Tensor, points: torch.Tensor, block_pairs: int
) -> torch.Tensor:
    """Counts from float32 blocks; pairs near a radius recounted exactly.

    A pair whose float32 squared distance is below ``r^2 - t`` is inside, above ``r^2 + t``
    outside, with ``t`` the tolerance of the centre and the block's largest point norm (which
    also covers rounding ``r^2`` itself); the pairs in between are decided on their exact
    distance.
    """
    distances = BlockDistances(centres, points)
    radii = radii.to(device=centres.device, dtype=torch.float64)
    bar = distances.to_block_units(radii.square())
    counts = torch.zeros(len(centres), dtype=torch.int64, device=centres.device)
    with full_precision_matmul():
        for rows, cols in block_slices(len(centres), len(points), block_pairs):
            block = distances.block(rows, cols)
            tol = distances.tolerance(distances.x_sq[rows], distances.y_sq[cols].max())
            tol = tol + distances.bound * bar[rows]
            low, high = (bar[rows] - tol).float()[:, None], (bar[rows] + tol).float()[:, None]
            # int32 sums: a bool sum would first copy the block to int64
            inside = (block < low).sum(dim=1, dtype=torch.int32)
            counts[rows] += inside
            near_rows = torch.nonzero((block <= high).sum(dim=1, dtype=torch.int32) > inside)
            near_rows = near_rows.flatten()
            if near_rows.numel():  # rare: recount the pairs of these rows within the bound
                sub = block[near_rows]
                near = (sub <= high[near_rows]) & (sub >= low[near_rows])
                pairs = torch.nonzero(near)
                i, j = near_rows[pairs[:, 0]] + rows.start, pairs[:, 1] + cols.start
                hit = exact_distances(centres[i], points[j]) < radii[i]
                counts.index_add_(0, i, hit.long())
    return counts


# -- KD-trees -------------------------------------------------------------------------------------


def _numpy(x: torch.Tensor) -> np.ndarray:
    return x.detach().to("cpu", torch.float64).numpy()


def _workers(queries: int) -> int:
    """Threads for a tree query: every core for many queries; one for few, where starting the
    threads costs more than they save (10,000 queries in 3-D)."""
    return -1 if queries >= 2**15 else 1


def _tree(points: torch.Tensor) -> cKDTree:
    """A KD-tree of ``points``, built the faster way (median splits and shrunk boxes cost more
    to build than they save in the queries of one metric)."""
    return cKDTree(_numpy(points), balanced_tree=False, compact_nodes=False)


def _kth_smallest_kdtree(queries: torch.Tensor, points: torch.Tensor, k: int) -> torch.Tensor:
    """The KD-tree's ``k + 4`` nearest of each query, their distances recomputed exactly, the
    k-th smallest of those taken.

    The tree sums its distances in another order than :func:`exact_distances`, so its k-th
    need not be the exact k-th where two distances tie to within the last bit. Every point the
    tree left out is at least the last kept tree distance away (to a relative ``1e-9``), which
    :func:`_kth_from_candidates` compares with the exact k-th.
    """
    keep = min(k + _EXTRA, len(points))
    tree_distances, index = _tree(points).query(
        _numpy(queries), k=list(range(1, keep + 1)), workers=_workers(len(queries))
    )
    farther = torch.from_numpy(tree_distances[:, -1] * (1 - _KDTREE_MARGIN)).square()
    if keep == len(points):  # every point is a candidate
        farther.fill_(torch.inf)
    index = torch.from_numpy(index).to(points.device)
    return _kth_from_candidates(queries, points, index, k, farther.to(queries.device))


def _count_within_kdtree(
    centres: torch.Tensor, radii: torch.Tensor, points: torch.Tensor
) -> torch.Tensor:
    """KD-tree counts within radii shrunk and grown by a relative ``1e-9``; the centres with a
    point in between are recounted exactly."""
    tree = _tree(points)
    c, r = _numpy(centres), _numpy(radii)
    workers = _workers(len(c))
    inner = tree.query_ball_point(c, r * (1 - _KDTREE_MARGIN), return_length=True, workers=workers)
    outer = tree.query_ball_point(c, r * (1 + _KDTREE_MARGIN), return_length=True, workers=workers)
    counts = torch.from_numpy(np.where(r > 0, inner, 0).astype(np.int64))
    for i in np.flatnonzero((outer > inner) & (r > 0)):
        near = tree.query_ball_point(c[i], r[i] * (1 + _KDTREE_MARGIN))
        near = torch.as_tensor(near, dtype=torch.long, device=points.device)
        counts[i] = int((exact_distances(centres[i], points[near]) < radii[i]).sum())
    return counts.to(centres.device)
