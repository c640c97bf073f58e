"""Pooling over seeds: a value's mean and spread, and a paired difference's interval.

Plain Python, so that ``zoo compare`` (tables of sweeps) and ``zoo touches`` (several
checkpoints) pool the same way without importing torch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: the normal quantile of a two-sided 95% interval, as ``zoo.metrics.paired_bootstrap`` reports
_Z95 = 1.959964


def mean_and_sd(values: Sequence[float]) -> tuple[float, float | None]:
    """The mean of the finite ``values`` (one a seed, say) and their sample standard deviation
    (``None`` with fewer than two; the mean NaN with none)."""
    finite = [float(v) for v in values if not math.isnan(v)]
    if not finite:
        return float("nan"), None
    mean = sum(finite) / len(finite)
    if len(finite) < 2:
        return mean, None
    return mean, math.sqrt(sum((v - mean) ** 2 for v in finite) / (len(finite) - 1))


def pooled_interval(
    means: Sequence[float], lows: Sequence[float], highs: Sequence[float]
) -> tuple[float, float, float]:
    """``(mean, low, high)`` of a paired difference pooled over seeds.

    Each seed ``s`` gives its mean difference ``d_s`` and its 95% paired bootstrap interval
    ``[l_s, h_s]`` over the items. Resampling the items within every seed and averaging the
    seeds' means has the standard error ``sqrt(sum se_s^2) / S`` with ``se_s = (h_s - l_s) /
    (2 * 1.96)``; the pooled interval is ``mean(d_s) -/+ 1.96`` of it. One seed keeps its own
    interval. It measures the items' sampling, as each seed's interval does; the seeds' own
    spread (:func:`mean_and_sd`) is the ``±`` beside it.
    """
    if len(means) == 1:
        return float(means[0]), float(lows[0]), float(highs[0])
    mean = sum(means) / len(means)
    se = math.sqrt(sum(((h - lo) / (2 * _Z95)) ** 2 for lo, h in zip(lows, highs, strict=True)))
    se /= len(means)
    return mean, mean - _Z95 * se, mean + _Z95 * se
