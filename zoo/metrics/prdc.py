"""Coverage and Density of generated samples (Naeem et al. 2020), as in the seed's Table II."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS

# Relative margin around each radius inside which a KD-tree count is rechecked exactly.
_MARGIN = 1e-9


def _norm(diff: np.ndarray) -> np.ndarray:
    return np.sqrt(np.square(diff).sum(axis=-1))


def knn_radii(real: np.ndarray, k: int) -> np.ndarray:
    """Distance of each real sample to its k-th nearest other real sample, ``(M,)``.

    As ``prdc``: the ``k + 1``-th smallest distance, the sample itself (at 0) included.
    """
    _, idx = cKDTree(real).query(real, k=k + 1)
    return _norm(real - real[idx[:, k]])


def fakes_inside(real: np.ndarray, fake: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """For each real sample ``i``, how many fakes lie strictly within ``radii[i]``, ``(M,)``.

    KD-tree counts with the radii shrunk and grown by a relative ``1e-9`` settle almost every
    sample; those with a fake in between are recounted with exact distances, so that the test is
    ``d < radius`` with ``d`` computed as the radii were.
    """
    tree = cKDTree(fake)
    inner = tree.query_ball_point(real, radii * (1 - _MARGIN), return_length=True)
    outer = tree.query_ball_point(real, radii * (1 + _MARGIN), return_length=True)
    counts = np.where(radii > 0, inner, 0)  # a ball of radius 0 holds nothing strictly
    for i in np.flatnonzero((outer > inner) & (radii > 0)):
        near = np.asarray(tree.query_ball_point(real[i], radii[i] * (1 + _MARGIN)), dtype=np.intp)
        counts[i] = np.count_nonzero(_norm(fake[near] - real[i]) < radii[i])
    return counts


class _RealFakeNeighbours(VectorSetMetric):
    """Accumulates fake (preds) and real (target) feature sets; counts fakes in real k-NN balls."""

    def __init__(self, k: int = 5, **kwargs) -> None:
        super().__init__(**kwargs)
        if k < 1:
            raise ValueError(f"{type(self).__name__}: k must be at least 1, got {k}")
        self.k = k
        self.add_set_state("preds")
        self.add_set_state("target")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        for name, x in (("preds", preds), ("target", target)):
            if x.ndim != 2:
                raise ValueError(
                    f"{type(self).__name__}: {name} must be a set of vectors (N, D), got shape "
                    f"{tuple(x.shape)}"
                )
        self.append_set("preds", preds)
        self.append_set("target", target)

    def _counts(self) -> tuple[np.ndarray, int]:
        """Per real sample the number of fakes strictly inside its k-NN ball, and the fake count."""
        fake, real = (self.gathered_set(n).cpu().numpy() for n in ("preds", "target"))
        name = type(self).__name__
        if len(real) <= self.k:
            raise ValueError(
                f"{name} with k={self.k} needs more than k real (target) samples, at least "
                f"{self.k + 1}; got {len(real)}. Update with more samples or lower k"
            )
        if len(fake) == 0:
            raise ValueError(f"{name} needs at least one generated (preds) sample, got none")
        if fake.shape[1] != real.shape[1]:
            raise ValueError(
                f"{name}: preds have dimension {fake.shape[1]} and target {real.shape[1]}; "
                "they must match"
            )
        return fakes_inside(real, fake, knn_radii(real, self.k)), len(fake)


@METRICS.register("coverage")
class Coverage(_RealFakeNeighbours):
    """Fraction of real samples whose k-NN ball holds at least one generated sample.

    Naeem et al. 2020, "Reliable Fidelity and Diversity Metrics for Generative Models", with the
    definitions of their reference ``prdc`` package: Euclidean distances; ``radius_i`` is the
    distance of real sample ``i`` to its ``k``-th nearest other real sample; with ``M`` real
    samples::

        Coverage = (1 / M) * sum_i 1[min_j d(real_i, fake_j) < radius_i]    (strict <)

    A diversity measure in ``[0, 1]``. ``update(preds, target)`` takes generated ``(N, D)`` and
    real ``(M, D)`` sets, accumulated over updates (and gathered across processes); ``compute``
    needs more than ``k`` real samples. Radii and counts come from KD-trees
    (``scipy.spatial.cKDTree``).

    Args:
        k: the number of nearest neighbours that sets each real sample's radius.

    Example:
        >>> real = torch.arange(0.0, 12.0, 2.0).unsqueeze(1)  # 0, 2, ..., 10: every radius is 2
        >>> metric = Coverage(k=1)
        >>> metric.update(torch.tensor([[1.0], [4.0]]), real)
        >>> metric.compute()  # 1 covers 0 and 2; 4 covers 4 only (2 and 6 are not strictly within)
        tensor(0.5000)
    """

    higher_is_better = True

    def compute(self) -> torch.Tensor:
        counts, _ = self._counts()
        return torch.tensor(float(np.mean(counts > 0)))


@METRICS.register("density")
class Density(_RealFakeNeighbours):
    """How many real k-NN balls hold each generated sample, on average, divided by ``k``.

    Naeem et al. 2020, "Reliable Fidelity and Diversity Metrics for Generative Models", with the
    definitions of their reference ``prdc`` package: Euclidean distances; ``radius_i`` is the
    distance of real sample ``i`` to its ``k``-th nearest other real sample; with ``N`` generated
    samples::

        Density = (1 / (k N)) * sum_j sum_i 1[d(fake_j, real_i) < radius_i]    (strict <)

    A fidelity measure, about 1 when the two sets come from the same distribution, and not
    bounded above. ``update(preds, target)`` takes generated ``(N, D)`` and real ``(M, D)`` sets,
    accumulated over updates (and gathered across processes); ``compute`` needs more than ``k``
    real samples. Radii and counts come from KD-trees (``scipy.spatial.cKDTree``).

    Args:
        k: the number of nearest neighbours that sets each real sample's radius.

    Example:
        >>> real = torch.arange(0.0, 12.0, 2.0).unsqueeze(1)  # 0, 2, ..., 10: every radius is 2
        >>> metric = Density(k=1)
        >>> metric.update(torch.tensor([[1.0], [4.0]]), real)
        >>> metric.compute()  # 1 lies in the balls of 0 and 2, 4 in that of 4: 3 / (k * 2)
        tensor(1.5000)
    """

    higher_is_better = True

    def compute(self) -> torch.Tensor:
        counts, n_fake = self._counts()
        return torch.tensor(float(counts.sum()) / (self.k * n_fake))
