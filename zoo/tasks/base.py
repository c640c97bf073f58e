"""The base class of zoo's tasks: a LightningModule that knows its recipe and its stage."""

from __future__ import annotations

import inspect
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import lightning as L
import torch

from zoo.errors import RecipeError
from zoo.tasks.lr_schedule import LRSchedule, check_lr_schedule
from zoo.tasks.optimizers import OptimizerSpec, configure, trainable
from zoo.tasks.required_stages import RequiredStage, check_present, take


class Task(L.LightningModule):
    """A trainable stage of a recipe (``task/<name>``).

    A task is an ordinary LightningModule; zoo adds three things:

    - ``stage`` names the stage (wandb's ``job_type``, the key in another recipe's
      ``requires``); ``monitor`` is the logged value that selects the best checkpoint and
      ``monitor_mode`` whether its lowest (``"min"``) or highest (``"max"``) value is best.
    - The resolved recipe and its hash are saved inside every checkpoint
      (``on_save_checkpoint``), so that :func:`zoo.load` rebuilds the task from the file alone.
    - :meth:`required_stages` is the table of the stages it requires (what it loads of each,
      frozen or fine-tuned); zoo checks the table when the recipe is composed, before anything
      is written, and loads each row before training, and again (the rows marked
      ``evaluation``: a compared model) when ``zoo eval`` rebuilds a checkpoint.
      :meth:`check_compatible` checks linked values against the datamodule.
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
    #: how many items this task's pictures show (0: none); a task that draws sets it from its
    #: ``pictures`` setting, the one meaning of that name (:meth:`draw_pictures`)
    pictures: int = 0
    #: the row of the evaluation table (``<split>/<row>/<metric>``) that is this stage's own
    #: model, saved in ``metrics.json``: ``zoo compare`` labels a run by it (``None``: no table)
    row_name: str | None = None
    #: whether a higher value of each metric is better (``None``: a measure, neither way), saved
    #: in ``metrics.json``: ``zoo fit`` marks its columns ↑ or ↓ and ``zoo compare`` the best
    higher_is_better: Mapping[str, bool | None] = MappingProxyType({})

    #: the optimiser settings of the recipe (``task.lr``, ...; :meth:`set_optimization`)
    lr: float = 1e-3
    weight_decay: float = 0.0
    lr_schedule: LRSchedule = "constant"
    warmup_steps: int = 0

    def __init__(self) -> None:
        super().__init__()
        self.recipe_yaml: str | None = None
        self.run_hash: str | None = None
        self.seed = 0

    def variant_rows(self) -> list[str]:
        """The rows of the evaluation table computed from this model's own outputs (its refined
        samples, its rollouts with the actions zeroed), as opposed to baselines and other stages
        that do not depend on it, saved in ``metrics.json``: ``zoo compare`` keeps them with the
        model they belong to (none by default)."""
        return []

    # -- optimisation -----------------------------------------------------------------------------

    def set_optimization(
        self,
        lr: float,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
    ) -> None:
        """Keep the recipe's optimiser settings, checked: a task's constructor takes them as
        ``lr``, ``weight_decay``, ``lr_schedule`` and ``warmup_steps`` and hands them here."""
        self.lr, self.weight_decay = lr, weight_decay
        self.set_lr_schedule(lr_schedule, warmup_steps)

    def set_lr_schedule(self, lr_schedule: LRSchedule = "constant", warmup_steps: int = 0) -> None:
        """Keep the schedule and warmup of every optimiser, checked (a task whose optimisers
        have learning rates of their own, ``lr_critic``, calls this alone)."""
        check_lr_schedule(lr_schedule, warmup_steps)
        self.lr_schedule, self.warmup_steps = lr_schedule, warmup_steps

    def optimizer_specs(self) -> list[OptimizerSpec]:
        """This task's optimisers (:mod:`zoo.tasks.optimizers`): one AdamW, ``model``, over the
        trainable parameters at :attr:`lr` and :attr:`weight_decay`, unless a task names
        others (a GAN's critic and generator)."""
        return [OptimizerSpec("model", trainable(self.parameters()), self.lr, self.weight_decay)]

    def configure_optimizers(self) -> Any:
        """:meth:`optimizer_specs`, each under :attr:`lr_schedule` with :attr:`warmup_steps`
        (the trainer's step budget is asked only for a cosine schedule, so a constant one
        needs no trainer: a plain PyTorch loop can call this)."""
        cosine = self.lr_schedule == "cosine"
        total = self.trainer.estimated_stepping_batches if cosine else math.inf
        specs = self.optimizer_specs()
        self._optimizer_names = [s.name for s in specs]  # for named_optimizers, once
        return configure(specs, self.lr_schedule, self.warmup_steps, total)

    def named_optimizers(self) -> dict[str, Any]:
        """The trainer's optimisers by the names of :meth:`optimizer_specs` (for manual
        optimisation: ``opt = self.named_optimizers()["critic"]``)."""
        optimizers = self.optimizers(use_pl_optimizer=True)
        if not isinstance(optimizers, list):
            optimizers = [optimizers]
        return dict(zip(self._optimizer_names, optimizers, strict=True))

    def step_lr_schedules(self) -> None:
        """Step every optimiser's schedule once (a task under manual optimisation calls this
        at the end of each training batch; Lightning steps them under automatic
        optimisation)."""
        schedulers = self.lr_schedulers()
        with warnings.catch_warnings():  # a schedule counts batches, also those on which its
            # optimiser did not step (a GAN's generator every n_critic-th): torch's warning
            # that the scheduler stepped first does not apply
            warnings.filterwarnings("ignore", message=r"Detected call of `lr_scheduler.step\(\)`")
            for scheduler in schedulers if isinstance(schedulers, list) else [schedulers]:
                if scheduler is not None:
                    scheduler.step()

    # -- stages and data ----------------------------------------------------------------------------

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

    def required_stages(self) -> list[RequiredStage]:
        """The table of stages this task requires (:mod:`zoo.tasks.required_stages`): which
        stage, the task class it must be, what is loaded of it and where, frozen or fine-tuned,
        and whether evaluating a checkpoint needs it again. None by default; it may depend on
        the task's settings (``compare_with``)."""
        return []

    def check_requirements(self, stages: set[str]) -> None:
        """Raise :class:`~zoo.errors.RecipeError` if ``requires:`` lacks a stage of
        :meth:`required_stages`; a task extends it for other checks made when the recipe is
        composed (a weight file that must exist)."""
        check_present(self, stages)

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        """Take what the required stages produced (their best checkpoints, by stage name)
        before training: every row of :meth:`required_stages` is checked and loaded."""
        self.required_checkpoints = dict(checkpoints)
        take(self, self.required_stages(), checkpoints)

    def evaluation_requirements(self) -> list[str]:
        """Required stages whose checkpoints an evaluation of this stage's checkpoint needs
        again: the rows of :meth:`required_stages` marked ``evaluation`` (a compared model)."""
        return list(dict.fromkeys(r.stage for r in self.required_stages() if r.evaluation))

    def use_evaluation_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        """Take the checkpoints of :meth:`evaluation_requirements`, by stage name, before an
        evaluation of a loaded checkpoint."""
        take(self, [r for r in self.required_stages() if r.evaluation], checkpoints)

    def draw_pictures(self, folder: Path) -> Mapping[str, Sequence[Path]]:
        """Write this evaluation's pictures into ``folder`` and return them by the key they are
        logged under (``{"samples": [path]}``; PNGs are logged as images, GIFs as videos).

        Called once a test has ended (``zoo fit``'s evaluation and ``zoo eval``'s), on the
        global rank only, without gradients and only when :attr:`pictures` is above 0, by
        :class:`zoo.tasks.pictures.Pictures`. None by default.
        """
        return {}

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
