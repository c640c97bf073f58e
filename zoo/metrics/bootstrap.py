"""A paired bootstrap interval for the difference of two methods measured on the same items."""

from __future__ import annotations

import numpy as np


def paired_bootstrap(
    a: np.ndarray, b: np.ndarray, resamples: int = 10_000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """The mean of ``a - b`` over items and its percentile bootstrap interval.

    Items are resampled with replacement, the same items for both methods (the pairing), so that
    what varies from item to item (an easy shape, a hard one) cancels out of the difference.
    Items where either value is NaN are left out.

    Args:
        a, b: ``(n,)`` one value an item for each method, items in the same order.
        resamples: bootstrap resamples.
        level: the interval's coverage.
        seed: the resampling's seed.

    Returns:
        ``(mean, low, high)``; all NaN when no item has both values.

    Example:
        >>> mean, low, high = paired_bootstrap(np.array([1.0, 1, 1, 0]), np.zeros(4))
        >>> mean, low <= mean <= high
        (0.75, True)
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"a and b must be (n,) alike, got {a.shape} and {b.shape}")
    if not 0 < level < 1 or resamples < 1:
        raise ValueError("level must lie in (0, 1) and resamples be >= 1")
    diff = (a - b)[np.isfinite(a) & np.isfinite(b)]
    if len(diff) == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = diff[rng.integers(0, len(diff), (resamples, len(diff)))].mean(axis=1)
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(means, [tail, 100 - tail])
    return float(diff.mean()), float(low), float(high)
