"""Squared maximum mean discrepancy of two sets of vectors (the paper's MMD^2 of latent codes)."""

from __future__ import annotations

import math
from typing import Any

import torch

from zoo.metrics.pairwise import (
    DEFAULT_BLOCK_PAIRS,
    BlockDistances,
    GrowingTensor,
    block_slices,
    check_block_pairs,
    exact_distances,
    full_precision_matmul,
    mask_lower_,
    upper_block_slices,
)
from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS

# Pairs drawn to bracket the median before the one pass over all pairs: at least this many (with
# fewer pairs, all are computed exactly), more for large sets (median_pairwise_distance).
_MEDIAN_SAMPLE = 2**18
# Exact distances computed at a time (pairs).
_EXACT_CHUNK = 2**14


def median_pairwise_distance(
    x: torch.Tensor, block_pairs: int = DEFAULT_BLOCK_PAIRS, seed: int = 0
) -> float:
    """The median Euclidean distance over the pairs ``i < j`` of the rows of ``x (N, D)``: the
    mean of the two middle values when the number of pairs is even, as
    ``numpy.median(scipy.spatial.distance.pdist(x))``, of the exact distances
    (:func:`~zoo.metrics.pairwise.exact_distances`; scipy's may differ in the last bit), in
    ``O(block_pairs)`` memory beyond the inputs and a band of pairs around the median.

    A random sample of pairs brackets the two middle ranks, widened by three times the
    rounding tolerance. One pass of float32 blocks counts the pairs below the bracket and keeps
    those inside it, which gives the two middle float32 values ``a``. The exact middle values
    lie among the pairs within twice the tolerance of ``a``, which are few: only they are
    computed exactly. For Gaussian-like data of 64 dimensions the band holds about 1 % of the
    pairs at 10,000 rows and 0.3 % at 50,000; far-out rows or hundreds of dimensions widen the
    tolerance, and with it the band. Should the sample's bracket miss (a chance below 1e-6),
    it doubles and the pass runs again. ``seed`` only picks the sample.

    Raises:
        ValueError: ``x`` holds NaN or infinite values.
    """
    if not torch.isfinite(x).all():
        raise ValueError("median_pairwise_distance: x holds NaN or infinite values")
    n = len(x)
    pairs = n * (n - 1) // 2
    ranks = torch.tensor([(pairs - 1) // 2, pairs // 2], device=x.device)
    if pairs <= _MEDIAN_SAMPLE:  # few enough to compute them all exactly
        every = torch.triu_indices(n, n, offset=1, device=x.device).T
        return float(_exact_pair_distances(x, every).sort().values[ranks].mean())
    # The sample's cost grows with its size S, the band's with 5 / sqrt(S) of the pairs: their
    # sum is least near S = (2.5 pairs)^(2/3); a sixteenth of the pairs at most.
    size = min(pairs // 16, max(_MEDIAN_SAMPLE, int((2.5 * pairs) ** (2 / 3))))
    generator = torch.Generator().manual_seed(seed)
    i = torch.randint(n, (size,), generator=generator)
    j = torch.randint(n - 1, (size,), generator=generator)
    j += j >= i  # a uniform other row
    sample = _exact_pair_distances(x, torch.stack([i, j], 1).to(x.device)).square().sort().values
    distances = BlockDistances(x, x)
    sample = distances.to_block_units(sample)
    largest = float(distances.x_sq.max())
    tol = distances.tolerance(largest, largest)  # over twice any pair's rounding
    width = 2.5 / math.sqrt(size)  # five standard deviations of the sample's quantile
    while True:
        if width < 0.5:  # the sample's bracket, widened so that the near band fits inside
            low = float(sample[int((0.5 - width) * len(sample))]) - 3 * tol
            high = float(sample[int((0.5 + width) * len(sample))]) + 3 * tol
        else:
            low, high = -math.inf, math.inf
        below, values, index = _pairs_between(distances, len(x), low, high, block_pairs)
        inner = ranks - below
        if inner.min() >= 0 and inner.max() < len(values):
            middle = values.sort().values[inner].double()
            near_low, near_high = float(middle.min()) - 2 * tol, float(middle.max()) + 2 * tol
            if near_low >= low and near_high < high:
                near = index[(values >= near_low) & (values <= near_high)]
                near = torch.stack([near // len(x), near % len(x)], dim=1)
                exact = _exact_pair_distances(x, near).sort().values
                return float(exact[inner - int((values < near_low).sum())].mean())
        if width >= 0.5:
            raise RuntimeError("median_pairwise_distance: no pass found the middle pairs")
        width *= 2


def _pairs_between(
    distances: BlockDistances, n: int, low: float, high: float, block_pairs: int
) -> tuple[int, torch.Tensor, torch.Tensor]:
    """Over the pairs ``i < j``: how many float32 squared distances lie below ``low``, and
    those in ``[low, high)`` with their pairs as flat indices ``i * n + j``."""
    below = 0
    values = GrowingTensor(torch.float32, distances.left.device)
    index = GrowingTensor(torch.int64, distances.left.device)
    with full_precision_matmul():
        for rows, cols in upper_block_slices(n, block_pairs):
            block = mask_lower_(distances.block(rows, cols), rows, cols)
            below += int((block < low).sum(dtype=torch.int32))  # not a copy to int64 first
            i, j = torch.nonzero((block >= low) & (block < high), as_tuple=True)
            values.extend(block[i, j])
            index.extend((i + rows.start) * n + (j + cols.start))
    return below, values.tensor(), index.tensor()


def _exact_pair_distances(x: torch.Tensor, pairs: torch.Tensor) -> torch.Tensor:
    """``(P,)`` exact distances of the row pairs ``pairs (P, 2)``, a chunk at a time, written
    into one output (kept chunks between the temporaries would fragment the heap)."""
    out = torch.empty(len(pairs), dtype=torch.float64, device=x.device)
    for start in range(0, len(pairs), _EXACT_CHUNK):
        p = pairs[start : start + _EXACT_CHUNK]
        out[start : start + len(p)] = exact_distances(x[p[:, 0]], x[p[:, 1]])
    return out


def gaussian_kernel_mean(
    x: torch.Tensor,
    y: torch.Tensor | None,
    bandwidth: float,
    block_pairs: int = DEFAULT_BLOCK_PAIRS,
) -> float:
    """Mean of ``exp(-|x_i - y_j|^2 / (2 h^2))`` over all pairs, or over the pairs ``i != j``
    of ``x`` with itself when ``y`` is ``None``; float32 blocks summed in float64."""
    total = torch.zeros((), dtype=torch.float64, device=x.device)
    distances = BlockDistances(x, x if y is None else y)
    gamma = -1.0 / distances.to_block_units(2.0 * bandwidth * bandwidth)
    with full_precision_matmul():
        if y is None:
            for rows, cols in upper_block_slices(len(x), block_pairs):
                block = mask_lower_(distances.block(rows, cols), rows, cols)
                total += block.mul_(gamma).exp_().sum(dtype=torch.float64)
            return float(2 * total / (len(x) * (len(x) - 1)))
        for rows, cols in block_slices(len(x), len(y), block_pairs):
            total += distances.block(rows, cols).mul_(gamma).exp_().sum(dtype=torch.float64)
        return float(total / (len(x) * len(y)))


@METRICS.register("mmd2")
class MMD2(VectorSetMetric):
    """Unbiased estimate of the squared maximum mean discrepancy with a Gaussian kernel.

    Gretton et al. 2012, "A Kernel Two-Sample Test" (the unbiased ``MMD^2_u``), as in the paper's
    Table II on latent codes. With ``k(x, y) = exp(-|x - y|^2 / (2 h^2))``, generated samples
    ``x_i`` (``N`` of them) and real samples ``y_j`` (``M``)::

        MMD^2 = mean_{i != j} k(x_i, x_j) + mean_{i != j} k(y_i, y_j) - 2 mean_{i, j} k(x_i, y_j)

    The estimator is unbiased, so it can be slightly negative when the two sets come from the
    same distribution. ``update(preds, target)`` takes sets ``(N, D)`` and ``(M, D)``; the sets
    are accumulated over updates (and gathered across processes), and ``compute`` needs at least
    two samples in each.

    The kernel sums run over blocks of ``block_pairs`` float32 squared distances on the sets'
    device, summed in float64, so memory stays ``O(block_pairs)`` whatever ``N`` and ``M``
    (:mod:`zoo.metrics.pairwise`); within a set only the pairs ``i < j`` are computed. The
    median bandwidth is exact (:func:`median_pairwise_distance`).

    Args:
        bandwidth: the kernel width ``h``. ``None`` uses the median pairwise Euclidean distance
            of the accumulated target set (over pairs ``i < j``), computed at ``compute``.
        block_pairs: pairs per block; any value gives the same result up to float32 rounding.

    Example:
        >>> metric = MMD2(bandwidth=1.0)
        >>> metric.update(torch.tensor([[0.0], [1.0]]), torch.tensor([[0.0], [1.0]]))
        >>> metric.compute()
        tensor(-0.3935)
    """

    higher_is_better = False

    def __init__(
        self,
        bandwidth: float | None = None,
        block_pairs: int = DEFAULT_BLOCK_PAIRS,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        if bandwidth is not None and not bandwidth > 0:
            raise ValueError(
                f"MMD2: bandwidth must be positive (or None for the median), got {bandwidth}"
            )
        self.bandwidth = bandwidth
        self.block_pairs = check_block_pairs(block_pairs, "MMD2")
        self.add_set_state("preds")
        self.add_set_state("target")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        self.append_set("preds", self.check_features("preds", preds))
        self.append_set("target", self.check_features("target", target))

    def compute(self) -> torch.Tensor:
        x, y = self.gathered_set("preds"), self.gathered_set("target")
        if len(x) < 2 or len(y) < 2:
            raise ValueError(
                f"MMD2 needs at least 2 samples in each set, got {len(x)} preds and {len(y)} "
                "target; update with more samples before compute"
            )
        self.check_same_width(x, y)
        h = self.bandwidth or median_pairwise_distance(y, self.block_pairs)
        if not h > 0:
            raise ValueError(
                "MMD2: the median pairwise distance of the target set is 0 (repeated samples); "
                "pass bandwidth= explicitly"
            )
        mmd2 = (
            gaussian_kernel_mean(x, None, h, self.block_pairs)
            + gaussian_kernel_mean(y, None, h, self.block_pairs)
            - 2 * gaussian_kernel_mean(x, y, h, self.block_pairs)
        )
        return torch.tensor(mmd2, dtype=torch.float32, device=x.device)
