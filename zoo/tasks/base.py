"""The base class of zoo's tasks: a LightningModule that knows its recipe and its stage."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import lightning as L
import torch

from zoo.errors import RecipeError


class Task(L.LightningModule):
    """A trainable stage of a recipe (``task/<name>``).

    A task is an ordinary LightningModule; zoo adds three things:

    - ``stage`` names the stage (wandb's ``job_type``, the key in another recipe's
      ``requires``); ``monitor`` is the logged value that selects the best checkpoint and
      ``monitor_mode`` whether its lowest (``"min"``) or highest (``"max"``) value is best.
    - The resolved recipe and its hash are saved inside every checkpoint
      (``on_save_checkpoint``), so that :func:`zoo.load` rebuilds the task from the file alone.
    - :meth:`use_requirements` receives the checkpoints of required stages before training and
      :meth:`check_compatible` and :meth:`check_requirements` check linked values and required
      stages when the recipe is composed, before anything is written. A stage that needs some
      of them again to evaluate a checkpoint (a compared model) names them in
      :meth:`evaluation_requirements`; ``zoo eval`` finds their runs by hash and hands them to
      :meth:`use_evaluation_requirements`.
    - ``seed`` is the recipe's seed (set when the recipe is composed or a checkpoint loaded):
      evaluation draws its random numbers from it, item by item
      (:mod:`zoo.models.item_random`).
    - ``frozen`` names submodules kept in eval mode on purpose (a frozen autoencoder): the fit
      does not warn about them.

    Several optimizers (a GAN) or several networks (a cascade) need nothing from zoo: use
    Lightning's manual optimization or several submodules, as in any LightningModule.

    One training step is one batch, whatever the number of optimizer steps taken on it: a
    recipe's ``trainer.max_steps`` and ``checkpoint_every`` count batches, and so does
    ``trainer.global_step`` under zoo (Lightning's own count, which adds up every optimizer's
    steps under manual optimization, is set back to one a batch by
    :class:`zoo.callbacks.OneStepPerBatch`).
    """

    zoo_kind = "task"
    stage = "task"
    monitor = "val/loss"
    #: the best checkpoint has the lowest (``min``) or the highest (``max``) ``monitor``
    monitor_mode: Literal["min", "max"] = "min"
    #: logged values printed in the one-line summary after each validation
    summary_keys: tuple[str, ...] = ("train/loss", "val/loss")
    #: submodules in eval mode on purpose during training (frozen networks)
    frozen: tuple[str, ...] = ()
    #: members of its datamodule's class that this task reads (methods, properties), checked on
    #: the class when a recipe is composed (:meth:`check_datamodule_class`), before any data
    #: is prepared; what else must agree (sizes, counts) :meth:`check_compatible` checks
    datamodule_needs: tuple[str, ...] = ()
    #: the data that has them, for the error (``"robot video (datamodule/robot_video, ...)"``)
    datamodule_reads: str = "its data"
    #: recipe settings of this task at a tiny size (under ``task.``), where its defaults would
    #: take minutes: a test, or a first try, runs every recipe of it in seconds
    tiny: tuple[str, ...] = ()
    #: the setting (under ``task.``) that switches this task's pictures off, if it draws any
    pictures_off: str | None = None
    #: the row of the evaluation table (``<split>/<row>/<metric>``) that is this stage's own
    #: model, saved in ``metrics.json``: ``zoo compare`` labels a run by it (``None``: no table)
    row_name: str | None = None
    #: whether a higher value of each metric is better (``None``: a measure, neither way), saved
    #: in ``metrics.json``: ``zoo fit`` marks its columns ↑ or ↓ and ``zoo compare`` the best
    higher_is_better: Mapping[str, bool | None] = MappingProxyType({})

    def __init__(self) -> None:
        super().__init__()
        self.recipe_yaml: str | None = None
        self.run_hash: str | None = None
        self.seed = 0

    @classmethod
    def check_datamodule_class(cls, datamodule_class: type, task_name: str) -> None:
        """Raise :class:`~zoo.errors.RecipeError` unless ``datamodule_class`` has every member
        of :attr:`datamodule_needs` (looked up statically: reading a property such as
        ``eval_splits`` would load the data)."""
        missing = [m for m in cls.datamodule_needs if not _has_static(datamodule_class, m)]
        if missing:
            raise RecipeError(
                f"task/{task_name} reads {cls.datamodule_reads} through "
                f"{', '.join(cls.datamodule_needs)}; the data node's {datamodule_class.__name__} "
                f"lacks {', '.join(missing)}"
            )

    def check_compatible(self, datamodule: L.LightningDataModule) -> None:
        """Raise :class:`~zoo.errors.RecipeError` if the datamodule cannot feed this task."""

    def check_requirements(self, stages: set[str]) -> None:
        """Raise :class:`~zoo.errors.RecipeError` if ``requires:`` lacks a stage this task needs."""

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        """Take what the required stages produced (their best checkpoints, by stage name)."""
        self.required_checkpoints = dict(checkpoints)

    def evaluation_requirements(self) -> list[str]:
        """Required stages whose checkpoints an evaluation of this stage's checkpoint needs
        again (none by default: a checkpoint carries what it trained with)."""
        return []

    def use_evaluation_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        """Take the checkpoints of :meth:`evaluation_requirements`, by stage name, before an
        evaluation of a loaded checkpoint."""

    def checkpoint_extras(self) -> dict[str, Any]:
        """What the task learned from its data besides weights (class names, ...), saved in
        the checkpoint as plain values and handed back by :meth:`restore_extras` on load."""
        return {}

    def restore_extras(self, extras: Mapping[str, Any]) -> None:
        """Take back what :meth:`checkpoint_extras` saved."""

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["zoo"] = {
            "recipe": self.recipe_yaml,
            "hash": self.run_hash,
            "task": type(self).__name__,
            "stage": self.stage,
            "extras": self.checkpoint_extras(),
        }


def _has_static(cls: type, name: str) -> bool:
    try:
        inspect.getattr_static(cls, name)
    except AttributeError:
        return False
    return True


def log_eval_metric(task: Task, key: str, metric_type: type, *args: torch.Tensor | float) -> None:
    """Update the metric of ``task.eval_metrics`` logged as ``key`` (a ``metric_type`` made on
    first use) and log it. Every evaluation value is a torchmetrics Metric, so that several
    processes reduce its state (sums and counts), not a mean of their means."""
    name = key.replace("/", "_")
    if name not in task.eval_metrics:
        task.eval_metrics[name] = metric_type().to(task.device)
    task.eval_metrics[name].update(*args)
    task.log(
        key,
        task.eval_metrics[name],
        on_epoch=True,
        add_dataloader_idx=False,
        metric_attribute=f"eval_metrics.{name}",
    )
