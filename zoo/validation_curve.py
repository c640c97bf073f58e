"""The validation curve of a fit: every validation's ``val/`` scalars by training step, written to
the run folder's ``validation.csv``, and whether the monitored one had flattened by the end.

"Trained until flat" is then a number a table can print: the monitor's range over the last
fifth of training (:func:`late_change`), from the last validation at or before 80 % of the
final step to the final step. A fit whose curve is still moving says so in ``metrics.json``
(``validation_curve``), beside the file it read.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import Callback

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


def late_change(
    rows: Sequence[Mapping[str, float]], key: str, fraction: float = LATE_FRACTION
) -> float | None:
    """The range (max - min) of ``key`` over the validations of the last ``fraction`` of
    training: from the last validation at or before ``(1 - fraction)`` of the final
    validation's step through the final one. ``None`` when fewer than two validations fall
    there (one validation, at the last step, shows no trend)."""
    points = [(r["step"], r[key]) for r in rows if key in r and not math.isnan(r[key])]
    if len(points) < 2:
        return None
    points.sort()
    final = points[-1][0]
    earlier = [i for i, (step, _) in enumerate(points) if step <= (1 - fraction) * final]
    if not earlier:
        return None
    values = [v for _, v in points[earlier[-1] :]]
    return float(max(values) - min(values))


def curve_summary(path: Path, monitor: str) -> dict[str, Any] | None:
    """What ``metrics.json`` records of a run's curve: the file, the monitor, the validations
    and the monitor's :func:`late_change` (``None`` without a curve)."""
    if not path.is_file():
        return None
    rows = read_curve(path)
    return {
        "file": path.name,
        "monitor": monitor,
        "validations": len(rows),
        "late_fraction": LATE_FRACTION,
        "late_change": late_change(rows, monitor),
    }


class ValidationCurve(Callback):
    """Appends a row to ``path`` (``validation.csv``) after every validation (not the sanity
    check): ``step``, ``epoch`` and the logged ``val/`` scalars. A resumed fit drops the rows
    after the step it resumed from, so the file is the curve of the weights trained."""

    def __init__(self, path: Path) -> None:
        self.path = path
        #: the curve so far (the file's rows), read once when training starts
        self.rows: list[dict[str, float]] = []

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        # here, not at fit start: a resumed fit's step is restored by now
        if trainer.global_rank != 0:
            return
        self.rows = []  # a callback fitted twice starts from its file, not from its last fit
        if self.path.is_file():
            self.rows = [r for r in read_curve(self.path) if r["step"] <= trainer.global_step]
            self._write(self.rows)

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        # here, not at the validation epoch's end: Lightning runs the callbacks' epoch-end
        # hooks before the module's, so what a task logs there would land a validation late
        if trainer.sanity_checking or trainer.global_rank != 0:
            return
        values = {
            k: float(v)
            for k, v in trainer.callback_metrics.items()
            if k.startswith("val/") and getattr(v, "numel", lambda: 1)() == 1
        }
        self.rows.append({"step": trainer.global_step, "epoch": trainer.current_epoch, **values})
        self._write(self.rows)

    def _write(self, rows: Sequence[Mapping[str, float]]) -> None:
        keys = ["step", "epoch", *sorted({k for r in rows for k in r} - {"step", "epoch"})]
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=keys, restval="")
            writer.writeheader()
            for row in rows:
                writer.writerow({k: _cell(row.get(k)) for k in keys})
        tmp.replace(self.path)


def _cell(value: float | None) -> str | int:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return int(value) if float(value).is_integer() and abs(value) < 2**53 else repr(float(value))
