"""The validation curve of a fit: every validation's ``val/`` scalars by training step, written to
the run folder's ``validation.csv`` (read back, and judged for flatness, by
:mod:`zoo.validation_stats`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import lightning as L
from lightning.pytorch.callbacks import Callback

from zoo.validation_stats import read_curve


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
