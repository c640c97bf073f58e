"""A task whose evaluation is a table: a row of metrics per model or baseline, per split, logged
as ``<split>/<row>/<metric>`` (what ``zoo fit`` prints and ``zoo compare`` reads)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from torch import nn

from zoo.metrics import paired_bootstrap
from zoo.plugin_api import check_method
from zoo.tasks.base import Task


class EvaluationTableTask(Task):
    """A :class:`Task` with an evaluation table.

    A subclass says which rows each split has (:meth:`eval_rows`, :meth:`split_eval_rows`) and
    makes a row (:meth:`new_metric_row`: a module with ``update(...)``, ``reset()`` and
    ``compute() -> {metric: value}`` whose states are torchmetrics states); its ``test_step``
    updates :meth:`metric_row`. The rows are made before a test, before Lightning moves the
    task to its device, so that their states sit there and are synchronised over processes;
    every process makes every row, whatever items it sees.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Refuse, in one line, a ``new_metric_row`` written for plugin API 1 (no arguments)."""
        super().__init_subclass__(**kwargs)
        for parameter in ("split", "row"):
            check_method(cls, "new_metric_row", parameter, "metric_row")

    def __init__(self) -> None:
        super().__init__()
        #: the evaluation table's rows, ``rows[split][row]`` (:meth:`build_metric_rows`)
        self.rows = nn.ModuleDict()

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        """A fresh row ``row`` of ``split``'s table."""
        raise NotImplementedError(
            f"{type(self).__name__} must implement new_metric_row(split, row)"
        )

    def eval_rows(self) -> list[str]:
        """The rows of the evaluation table."""
        raise NotImplementedError(f"{type(self).__name__} must implement eval_rows()")

    def split_eval_rows(self, split: str) -> list[str]:
        """The rows of ``split``'s table (by default :meth:`eval_rows`, the same for every
        split)."""
        return self.eval_rows()

    def eval_split(self, dataloader_idx: int) -> str:
        """The split of the test dataloader ``dataloader_idx``: the datamodule's
        ``eval_splits[dataloader_idx]``."""
        return self.datamodule.eval_splits[dataloader_idx]

    @property
    def datamodule(self):
        """The attached Trainer's datamodule."""
        return self.trainer.datamodule

    def build_metric_rows(self, splits: Sequence[str]) -> None:
        """Make the table, a fresh :meth:`new_metric_row` for every split and every row of
        :meth:`split_eval_rows`, on the task's device."""
        self.rows = nn.ModuleDict(
            {
                split: nn.ModuleDict(
                    {row: self.new_metric_row(split, row) for row in self.split_eval_rows(split)}
                )
                for split in splits
            }
        ).to(self.device)

    def setup(self, stage: str) -> None:
        """Before a test, make the evaluation rows."""
        datamodule = self.trainer.datamodule if self._trainer is not None else None
        if stage == "test" and datamodule is not None:
            self.build_metric_rows(datamodule.eval_splits)

    def metric_row(self, split: str, row: str) -> nn.Module:
        """The evaluation row ``row`` of ``split`` (:meth:`build_metric_rows` made it)."""
        if split not in self.rows or row not in self.rows[split]:
            raise KeyError(
                f"no evaluation row {split}/{row}; the rows are "
                f"{[f'{s}/{r}' for s in self.rows for r in self.rows[s]]} "
                "(add it to eval_rows())"
            )
        return self.rows[split][row]

    def log_paired_difference(
        self, split: str, versus: str, metric: str, mine: np.ndarray, theirs: np.ndarray
    ) -> None:
        """Log the model's ``metric`` minus row ``versus``'s, over the same items of ``split``
        (``(n,)`` each, in the same order), with its paired bootstrap 95 % interval
        (:func:`~zoo.metrics.paired_bootstrap`, seeded by the recipe's seed), as
        ``<split>_difference/model_vs_<versus>/<metric>`` and ``..._low``, ``..._high``: the
        table ``zoo fit`` prints under ``<split>_difference``. An interval that excludes 0
        tells the two apart on these items."""
        mean, low, high = paired_bootstrap(mine, theirs, seed=self.seed)
        for suffix, value in (("", mean), ("_low", low), ("_high", high)):
            key = f"{split}_difference/model_vs_{versus}/{metric}{suffix}"
            self.log(key, value, add_dataloader_idx=False)

    def on_test_epoch_start(self) -> None:
        for split_rows in self.rows.values():
            for row in split_rows.values():
                row.reset()

    def on_test_epoch_end(self) -> None:
        """Log every row's metrics as ``<split>/<row>/<metric>``."""
        for split, split_rows in self.rows.items():
            for row, metrics in split_rows.items():
                for name, value in metrics.compute().items():
                    self.log(f"{split}/{row}/{name}", value, add_dataloader_idx=False)
