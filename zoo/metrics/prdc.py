"""Coverage and Density of generated samples (Naeem et al. 2020), as in the paper's Table II."""

from __future__ import annotations

import hashlib
from typing import Any

import torch

from zoo.metrics.neighbours import NeighbourMethod, count_within, knn_radii
from zoo.metrics.pairwise import DEFAULT_BLOCK_PAIRS, check_block_pairs
from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS

# The counts of the last (real, fake, k) computed, under a digest of the sets: a Coverage and a
# Density of the same sets (the usual pair) share one computation. One tuple, replaced whole,
# so a thread reads a key and its own counts.
_last_counts: tuple[bytes, torch.Tensor] | None = None


def _digest(real: torch.Tensor, fake: torch.Tensor, k: int) -> bytes:
    """BLAKE2 of both sets' shapes, dtypes and bytes, and ``k``: a few milliseconds at
    10,000 x 64, where the counts take most of a second."""
    digest = hashlib.blake2b(digest_size=16)
    for part in (real, fake):
        digest.update(repr((tuple(part.shape), part.dtype)).encode())
        digest.update(part.detach().cpu().contiguous().numpy())  # its buffer, not a copy
    digest.update(str(k).encode())
    return digest.digest()


def shared_counts(
    real: torch.Tensor, fake: torch.Tensor, k: int, method: NeighbourMethod, block_pairs: int
) -> torch.Tensor:
    """For each real sample the number of fakes strictly inside its k-NN ball, ``(M,)``;
    the last result is kept and reused for the same sets and ``k`` (the method and block size
    change no count, so they are not in the key)."""
    global _last_counts
    key = _digest(real, fake, k)
    last = _last_counts
    if last is not None and last[0] == key:
        return last[1].to(real.device)
    radii = knn_radii(real, k, method, block_pairs)
    counts = count_within(real, radii, fake, method, block_pairs)
    _last_counts = (key, counts)
    return counts


class _RealFakeNeighbours(VectorSetMetric):
    """Accumulates fake (preds) and real (target) feature sets; counts fakes in real k-NN balls."""

    def __init__(
        self,
        k: int = 5,
        method: NeighbourMethod = "auto",
        block_pairs: int = DEFAULT_BLOCK_PAIRS,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        if k < 1:
            raise ValueError(f"{type(self).__name__}: k must be at least 1, got {k}")
        self.k = k
        self.method = method
        self.block_pairs = check_block_pairs(block_pairs, type(self).__name__)
        self.add_set_state("preds")
        self.add_set_state("target")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        for name, x in (("preds", preds), ("target", target)):
            self.check_features(name, x)
        self.append_set("preds", preds)
        self.append_set("target", target)

    def _counts(self) -> tuple[torch.Tensor, int]:
        """Per real sample the number of fakes strictly inside its k-NN ball ``(M,)``, and the
        number of fakes."""
        fake, real = self.gathered_set("preds"), self.gathered_set("target")
        name = type(self).__name__
        if len(real) <= self.k:
            raise ValueError(
                f"{name} with k={self.k} needs more than k real (target) samples, at least "
                f"{self.k + 1}; got {len(real)}. Update with more samples or lower k"
            )
        if len(fake) == 0:
            raise ValueError(f"{name} needs at least one generated (preds) sample, got none")
        self.check_same_width(fake, real)
        return shared_counts(real, fake, self.k, self.method, self.block_pairs), len(fake)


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
    needs more than ``k`` real samples. Radii and counts are exact
    (:mod:`zoo.metrics.neighbours`: float32 blocks on the sets' device, or KD-trees in low
    dimensions).

    Args:
        k: the number of nearest neighbours that sets each real sample's radius.
        method: ``"auto"`` (KD-trees for at most 8 dimensions, blocks otherwise),
            ``"blocks"`` or ``"kdtree"``; every method gives the same value.
        block_pairs: pairs per block of the ``"blocks"`` method; it changes no value.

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
        return (counts > 0).double().mean().float()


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
    real samples. Radii and counts are exact, as in :class:`Coverage`.

    Args:
        k, method, block_pairs: as in :class:`Coverage`.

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
        return torch.tensor(float(counts.sum()) / (self.k * n_fake), device=counts.device)
