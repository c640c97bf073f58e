"""Squared maximum mean discrepancy of two sets of vectors (the seed's MMD^2 of latent codes)."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.distance import pdist

from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS


def _features(x: torch.Tensor, name: str) -> torch.Tensor:
    if x.ndim != 2:
        raise ValueError(
            f"MMD2: {name} must be a set of vectors (N, D), got shape {tuple(x.shape)}"
        )
    return x.detach()


def median_pairwise_distance(x: torch.Tensor) -> float:
    """The median Euclidean distance over the pairs ``i < j`` of the rows of ``x``."""
    return float(np.median(pdist(x.detach().to("cpu", torch.float64).numpy())))


@METRICS.register("mmd2")
class MMD2(VectorSetMetric):
    """Unbiased estimate of the squared maximum mean discrepancy with a Gaussian kernel.

    Gretton et al. 2012, "A Kernel Two-Sample Test" (the unbiased ``MMD^2_u``), as in the seed's
    Table II on latent codes. With ``k(x, y) = exp(-|x - y|^2 / (2 h^2))``, generated samples
    ``x_i`` (``N`` of them) and real samples ``y_j`` (``M``)::

        MMD^2 = mean_{i != j} k(x_i, x_j) + mean_{i != j} k(y_i, y_j) - 2 mean_{i, j} k(x_i, y_j)

    The estimator is unbiased, so it can be slightly negative when the two sets come from the
    same distribution. ``update(preds, target)`` takes sets ``(N, D)`` and ``(M, D)``; the sets
    are accumulated over updates (and gathered across processes), and ``compute`` needs at least
    two samples in each. Kernel matrices are dense: memory grows as ``(N + M)^2``.

    Args:
        bandwidth: the kernel width ``h``. ``None`` uses the median pairwise Euclidean distance
            of the accumulated target set (over pairs ``i < j``), computed at ``compute``.

    Example:
        >>> metric = MMD2(bandwidth=1.0)
        >>> metric.update(torch.tensor([[0.0], [1.0]]), torch.tensor([[0.0], [1.0]]))
        >>> metric.compute()
        tensor(-0.3935)
    """

    higher_is_better = False

    def __init__(self, bandwidth: float | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        if bandwidth is not None and not bandwidth > 0:
            raise ValueError(
                f"MMD2: bandwidth must be positive (or None for the median), got {bandwidth}"
            )
        self.bandwidth = bandwidth
        self.add_set_state("preds")
        self.add_set_state("target")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        self.append_set("preds", _features(preds, "preds"))
        self.append_set("target", _features(target, "target"))

    def compute(self) -> torch.Tensor:
        x, y = self.gathered_set("preds"), self.gathered_set("target")
        if len(x) < 2 or len(y) < 2:
            raise ValueError(
                f"MMD2 needs at least 2 samples in each set, got {len(x)} preds and {len(y)} "
                "target; update with more samples before compute"
            )
        if x.shape[1] != y.shape[1]:
            raise ValueError(
                f"MMD2: preds have dimension {x.shape[1]} and target {y.shape[1]}; they must match"
            )
        h = self.bandwidth if self.bandwidth is not None else median_pairwise_distance(y)
        if not h > 0:
            raise ValueError(
                "MMD2: the median pairwise distance of the target set is 0 (repeated samples); "
                "pass bandwidth= explicitly"
            )
        gamma = 1.0 / (2.0 * h * h)

        def kernel(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            return torch.exp(-gamma * torch.cdist(a, b).square())

        def mean_off_diagonal(k: torch.Tensor) -> torch.Tensor:
            n = k.shape[0]
            return (k.sum() - k.diagonal().sum()) / (n * (n - 1))

        mmd2 = (
            mean_off_diagonal(kernel(x, x))
            + mean_off_diagonal(kernel(y, y))
            - 2 * kernel(x, y).mean()
        )
        return mmd2.float()
