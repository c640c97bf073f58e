"""A run's ``validation.csv`` read back, and how flat its monitor ended: what ``metrics.json``
records of it (``validation_curve``) and what ``zoo compare`` prints. Pure Python (no torch), so
reading runs stays fast; :mod:`zoo.validation_curve` writes the file.

"Trained until flat" is a number a table can print: the monitor's range over the last fifth of
training (:func:`late_change`), from the last validation at or before 80 % of the final step to
the final step. A range counts noise as well as a rise: a GAN whose validation jitters by 0.03
from one validation to the next never has a small range, however long it trains.
:func:`late_trend` tells the two apart: the monitor's mean over the last fifth minus its mean
over the fifth before.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: the file in the run folder
CURVE_FILE = "validation.csv"
#: the share of training at its end over which :func:`late_change` measures the monitor
LATE_FRACTION = 0.2


def read_curve(path: Path) -> list[dict[str, float]]:
    """The rows of a ``validation.csv``: ``step`` and each ``val/`` key, as floats (a key
    missing at a validation is NaN)."""
    with open(path, newline="") as f:
        return [
            {k: float(v) if v not in ("", None) else math.nan for k, v in row.items()}
            for row in csv.DictReader(f)
        ]


def _points(rows: Sequence[Mapping[str, float]], key: str) -> list[tuple[float, float]]:
    """``(step, value)`` of every validation that logged ``key`` (not NaN), by step."""
    return sorted((r["step"], r[key]) for r in rows if key in r and not math.isnan(r[key]))


def late_change(
    rows: Sequence[Mapping[str, float]], key: str, fraction: float = LATE_FRACTION
) -> float | None:
    """The range (max - min) of ``key`` over the validations of the last ``fraction`` of
    training: from the last validation at or before ``(1 - fraction)`` of the final
    validation's step through the final one. ``None`` when fewer than two validations fall
    there (one validation, at the last step, shows no trend)."""
    points = _points(rows, key)
    if len(points) < 2:
        return None
    final = points[-1][0]
    earlier = [i for i, (step, _) in enumerate(points) if step <= (1 - fraction) * final]
    if not earlier:
        return None
    values = [v for _, v in points[earlier[-1] :]]
    return float(max(values) - min(values))


def late_trend(
    rows: Sequence[Mapping[str, float]], key: str, fraction: float = LATE_FRACTION
) -> float | None:
    """The mean of ``key`` over the validations after ``(1 - fraction)`` of the final
    validation's step, minus its mean over those after ``(1 - 2 * fraction)`` of it up to
    there: how far the monitor still moved on average, which validation-to-validation noise
    does not inflate. Positive while a higher-is-better monitor rises. ``None`` when either
    window holds no validation."""
    points = _points(rows, key)
    if not points:
        return None
    final = points[-1][0]
    late = [v for step, v in points if step > (1 - fraction) * final]
    before = [
        v for step, v in points if (1 - 2 * fraction) * final < step <= (1 - fraction) * final
    ]
    if not late or not before:
        return None
    return float(sum(late) / len(late) - sum(before) / len(before))


def curve_summary(path: Path, monitor: str) -> dict[str, Any] | None:
    """What ``metrics.json`` records of a run's curve: the file, the monitor, the validations
    and the monitor's :func:`late_change` and :func:`late_trend` (``None`` without a curve)."""
    if not path.is_file():
        return None
    rows = read_curve(path)
    return {
        "file": path.name,
        "monitor": monitor,
        "validations": len(rows),
        "late_fraction": LATE_FRACTION,
        "late_change": late_change(rows, monitor),
        "late_trend": late_trend(rows, monitor),
    }
