"""Composing a recipe into a task, a datamodule and a Trainer, and fitting its stages.

A run lives in ``$ZOO_HOME/runs/<recipe-name>/<hash>/``::

    recipe.yaml        the resolved recipe (required stages included)
    checkpoints/       best.ckpt (lowest ``task.monitor``) and last.ckpt
    metrics.json       written last: its presence marks the run finished
    csv/ or wandb/     the logger's own files

Required stages (``requires:``) are fitted first, or reused when a finished run with their hash
exists anywhere under ``$ZOO_HOME/runs``.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import Callback, ModelCheckpoint

from zoo.errors import RecipeError
from zoo.paths import runs_root
from zoo.recipe import Recipe
from zoo.registry import DATAMODULES, TASKS, check_arguments
from zoo.tasks.base import Task

log = logging.getLogger("zoo")

# Trainer arguments that zoo sets itself from the recipe's other sections.
_ZOO_TRAINER_ARGS = ("logger", "callbacks", "default_root_dir", "enable_checkpointing")


@dataclass
class Composition:
    """A recipe built into the objects that train it (nothing written yet)."""

    recipe: Recipe
    task: Task
    datamodule: L.LightningDataModule
    trainer_kwargs: dict[str, Any]
    requires: dict[str, Composition]


def compose(recipe: Recipe) -> Composition:
    """Build the task, datamodule and Trainer arguments of ``recipe`` and of every required
    stage, checking keys, types and links. Writes nothing.

    Raises:
        RecipeError: the first problem found, with its place in the recipe.
    """
    requires = {stage: compose(sub) for stage, sub in recipe.requires.items()}
    L.seed_everything(int(recipe.cfg.get("seed", 0)), workers=True, verbose=False)
    task = TASKS.build(recipe.cfg["task"], "task")
    if not isinstance(task, Task):
        raise RecipeError(f"task/{recipe.task_name} is not a zoo.tasks.Task")
    datamodule = stage_datamodule(recipe, task)
    task.check_compatible(datamodule)
    task.check_requirements(set(recipe.requires))
    trainer_cfg = dict(recipe.cfg.get("trainer") or {})
    for key in _ZOO_TRAINER_ARGS:
        if key in trainer_cfg:
            raise RecipeError(
                f"trainer.{key} is set by zoo; use the recipe's `logger:` section or remove it"
            )
    trainer_kwargs = check_arguments(L.Trainer, trainer_cfg, "lightning.Trainer", "trainer")
    task.recipe_yaml = recipe.to_yaml()
    task.run_hash = recipe.hash
    return Composition(recipe, task, datamodule, trainer_kwargs, requires)


def stage_datamodule(recipe: Recipe, task: Task) -> L.LightningDataModule:
    """The recipe's datamodule, with the task's own batch size when it has one (a stage may
    share its data node with another stage through a link and still batch differently)."""
    datamodule = DATAMODULES.build(recipe.cfg["data"], "data")
    if getattr(task, "batch_size", None):
        datamodule.batch_size = task.batch_size
    return datamodule


# -- run folders ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunFolder:
    """The folder of one run and what it holds."""

    path: Path

    @classmethod
    def of(cls, recipe: Recipe) -> RunFolder:
        return cls(runs_root() / recipe.name / recipe.hash)

    @property
    def metrics_file(self) -> Path:
        return self.path / "metrics.json"

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / "checkpoints"

    @property
    def best_checkpoint(self) -> Path:
        return self.checkpoint_dir / "best.ckpt"

    @property
    def finished(self) -> bool:
        return self.metrics_file.is_file()

    def metrics(self) -> dict[str, Any]:
        return json.loads(self.metrics_file.read_text())


def find_finished_run(run_hash: str) -> RunFolder | None:
    """A finished run with this hash under any recipe name, or ``None``."""
    for path in sorted(runs_root().glob(f"*/{run_hash}")):
        if RunFolder(path).finished:
            return RunFolder(path)
    return None


def list_runs() -> list[RunFolder]:
    """Every run folder, newest first."""
    folders = [RunFolder(p) for p in runs_root().glob("*/*") if (p / "recipe.yaml").is_file()]
    return sorted(folders, key=lambda f: (f.path / "recipe.yaml").stat().st_mtime, reverse=True)


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to a temporary name, then rename; NaN (an undefined metric) becomes null."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(_nan_to_none(obj), indent=2, default=float, allow_nan=False))
    tmp.replace(path)


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, float) and obj != obj:
        return None
    return obj


# -- fitting --------------------------------------------------------------------------------------


class EpochSummary(Callback):
    """Logs one line of the task's ``summary_keys`` after each epoch with a validation."""

    def __init__(self, keys: tuple[str, ...], echo: Callable[[str], None]) -> None:
        self.keys = keys
        self.echo = echo
        self._validated = False

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._validated = not trainer.sanity_checking

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if not self._validated or trainer.global_rank != 0:
            return
        self._validated = False
        metrics = trainer.callback_metrics
        parts = [f"{k} {float(metrics[k]):.4f}" for k in self.keys if k in metrics]
        self.echo(f"epoch {trainer.current_epoch} step {trainer.global_step}: " + "  ".join(parts))


def make_logger(recipe: Recipe, stage: str, run_dir: Path, group: str | None = None) -> Any:
    """The recipe's ``logger``: wandb (offline unless ``WANDB_MODE`` says otherwise), csv or none.

    wandb's group is ``group`` (a sweep's name) or the recipe's name."""
    if recipe.logger == "none":
        return False
    if recipe.logger == "csv":
        from lightning.pytorch.loggers import CSVLogger

        return CSVLogger(save_dir=run_dir, name="csv", version="")
    from lightning.pytorch.loggers import WandbLogger

    os.environ.setdefault("WANDB_MODE", "offline")
    os.environ.setdefault("WANDB_SILENT", "true")
    return WandbLogger(
        project=os.environ.get("WANDB_PROJECT", "zoo"),
        name=f"{recipe.name}-{recipe.hash[:8]}",
        id=recipe.hash,
        group=group or recipe.name,
        job_type=stage,
        save_dir=str(run_dir),
        config=recipe.cfg,
    )


@dataclass
class FitResult:
    run: RunFolder
    metrics: dict[str, Any]
    trained: bool


def fit(
    recipe: Recipe,
    fresh: bool = False,
    echo: Callable[[str], None] = log.info,
    composition: Composition | None = None,
    group: str | None = None,
) -> FitResult:
    """Fit ``recipe``'s required stages (or reuse them) and then the recipe itself.

    A finished run of the same resolved recipe is reported instead of trained again, unless
    ``fresh``; ``fresh`` applies to this stage only, never to reused required stages. ``group``
    names the wandb group of every run fitted here (default: each recipe's name).
    """
    comp = composition or compose(recipe)  # every problem of every stage surfaces before any write
    run = RunFolder.of(recipe)
    if run.finished and not fresh:
        echo(f"{recipe.name}: already finished in {run.path} (use --fresh to train again)")
        return FitResult(run, run.metrics(), trained=False)
    checkpoints = {}
    for stage, sub in recipe.requires.items():
        found = find_finished_run(sub.hash)
        if found is not None:
            echo(f"requires.{stage}: reusing {sub.name} run {sub.hash} ({found.path})")
        else:
            echo(
                f"requires.{stage}: no finished {sub.name} run with hash {sub.hash}; fitting it first"
            )
            found = fit(sub, echo=echo, composition=comp.requires[stage], group=group).run
        checkpoints[stage] = found.best_checkpoint
    if run.path.exists():
        if not fresh:
            echo(f"{recipe.name}: an unfinished run is in {run.path}; starting it over")
        shutil.rmtree(run.path)
    return _train(comp, run, checkpoints, echo, group)


def _train(
    comp: Composition,
    run: RunFolder,
    checkpoints: dict[str, Path],
    echo: Callable[[str], None],
    group: str | None = None,
) -> FitResult:
    recipe, task, datamodule = comp.recipe, comp.task, comp.datamodule
    run.path.mkdir(parents=True)
    (run.path / "recipe.yaml").write_text(recipe.to_yaml())
    echo(f"{recipe.name}: training stage {task.stage} in {run.path}")
    started = time.perf_counter()
    datamodule.prepare_data()
    prepared = time.perf_counter()
    task.use_requirements(checkpoints)
    # training draws its own random numbers from the recipe's seed, whatever ran before it
    L.seed_everything(int(recipe.cfg.get("seed", 0)), workers=True, verbose=False)
    saver = ModelCheckpoint(
        dirpath=run.checkpoint_dir,
        filename="best",
        monitor=task.monitor,
        mode="min",
        save_last=True,
    )
    logger = make_logger(recipe, task.stage, run.path, group)
    trainer = L.Trainer(
        default_root_dir=run.path,
        logger=logger,
        callbacks=[saver, EpochSummary(task.summary_keys, echo)],
        **comp.trainer_kwargs,
    )
    trainer.fit(task, datamodule=datamodule)
    fitted = time.perf_counter()
    best = Path(saver.best_model_path) if saver.best_model_path else Path(saver.last_model_path)
    if best != run.best_checkpoint:
        shutil.copyfile(best, run.best_checkpoint)
    results = trainer.test(
        task,
        datamodule=datamodule,
        ckpt_path=str(run.best_checkpoint),
        verbose=False,
        weights_only=True,
    )
    tested = time.perf_counter()
    values = {k: float(v) for result in results for k, v in result.items()}
    metrics = {
        **run_info(recipe.name, task, recipe.hash, run.best_checkpoint),
        "group": group or recipe.name,
        "steps": trainer.global_step,
        "wall_time_s": {
            "prepare": round(prepared - started, 2),
            "fit": round(fitted - prepared, 2),
            "test": round(tested - fitted, 2),
        },
        "metrics": values,
    }
    if trainer.logger:
        trainer.logger.log_metrics(
            {f"final/{k}": v for k, v in values.items()}, step=trainer.global_step
        )
        trainer.logger.finalize("success")
        if recipe.logger == "wandb":
            trainer.logger.experiment.finish()
    write_json_atomic(run.metrics_file, metrics)
    echo(f"{recipe.name}: finished in {run.path}")
    return FitResult(run, metrics, trained=True)


def _flatten(results: list[dict[str, Any]]) -> dict[str, float]:
    return {k: float(v) for result in results for k, v in result.items()}


def run_info(name: str, task: Task, run_hash: str | None, checkpoint: Path) -> dict[str, Any]:
    """The head of a ``metrics.json``: what ran, and how ``zoo compare`` reads its metrics
    (``row``: the task's own row of ``split/row/metric`` keys; ``higher_is_better`` by metric)."""
    return {
        "recipe": name,
        "stage": task.stage,
        "hash": run_hash,
        "checkpoint": str(checkpoint),
        "row": getattr(task, "row_name", None),
        "higher_is_better": dict(getattr(task, "higher_is_better", {})),
    }


def evaluate_checkpoint(path: Path, task_settings: dict[str, Any] | None = None) -> dict[str, Any]:
    """Test a checkpoint on its recipe's evaluation splits; the metrics in ``metrics.json``'s form.

    ``task_settings`` change evaluation settings of the task first (``{"sample_steps": 5}``);
    they are recorded under ``"settings"``.

    Raises:
        UsageError: the file is missing, unreadable or not a zoo checkpoint.
    """
    from zoo.checkpoint import load, read_checkpoint

    info = read_checkpoint(path)["zoo"]
    task = load(path, task_settings)
    recipe = Recipe.from_yaml(info["recipe"])
    datamodule = stage_datamodule(recipe, task)
    trainer_kwargs = {
        k: v
        for k, v in (recipe.cfg.get("trainer") or {}).items()
        if k in ("accelerator", "devices", "precision")
    }
    trainer = L.Trainer(
        logger=False,
        enable_checkpointing=False,
        enable_model_summary=False,
        default_root_dir=Path(path).resolve().parent.parent,  # the run folder: pictures go there
        **trainer_kwargs,
    )
    L.seed_everything(int(recipe.cfg.get("seed", 0)), workers=True, verbose=False)
    started = time.perf_counter()
    results = trainer.test(task, datamodule=datamodule, verbose=False)
    return {
        **run_info(recipe.name, task, info.get("hash"), Path(path)),
        "settings": dict(task_settings or {}),
        "wall_time_s": {"test": round(time.perf_counter() - started, 2)},
        "metrics": _flatten(results),
    }
