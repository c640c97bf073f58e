"""Composing a recipe into a task, a datamodule and a Trainer, and fitting its stages.

A run lives in a run folder (:mod:`zoo.run_folder`). Required stages (``requires:``) are
fitted first, or reused when a finished run with their hash exists anywhere under
``$ZOO_HOME/runs``. An unfinished run with a readable ``last.ckpt`` is resumed; one that fails
before its first checkpoint is removed.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.utilities.exceptions import MisconfigurationException

from zoo.callbacks import (
    AtomicCheckpointIO,
    BestCheckpoint,
    EpochSummary,
    LogIntervalWithinEpoch,
    NonFiniteLoss,
    OneStepPerBatch,
    StageClock,
    StepSeed,
)
from zoo.checkpoint import read_checkpoint
from zoo.console import quiet_lightning
from zoo.data.cache import CacheFolder
from zoo.errors import RecipeError, UsageError, ZooError
from zoo.launch import launcher_environment_restored, watch_children
from zoo.paths import runs_root
from zoo.progress import FitPlan, PlannedStage, recorded_time
from zoo.recipe import Recipe
from zoo.registry import DATAMODULES, TASKS, check_arguments
from zoo.run_folder import (
    ResumePoint,
    RunFolder,
    find_finished_run,
    list_runs,
    write_json_atomic,
)
from zoo.run_lock import RunLock
from zoo.tasks.base import Task
from zoo.tasks.pictures import Pictures
from zoo.validation_curve import ValidationCurve
from zoo.validation_stats import CURVE_FILE, curve_summary

__all__ = [
    "Composition",
    "ResumePoint",
    "RunFolder",
    "compose",
    "evaluate_checkpoint",
    "find_finished_run",
    "fit",
    "list_runs",
    "write_json_atomic",
]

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


def compose(recipe: Recipe, place: str = "") -> Composition:
    """Build the task, datamodule and Trainer arguments of ``recipe`` and of every required
    stage, checking keys, types and links. Writes nothing.

    Args:
        place: where ``recipe`` sits in the recipe being composed (``"requires.vae."`` for a
            required stage), the prefix of the places that errors name.

    Raises:
        RecipeError: the first problem found, with its place in the recipe.
    """
    requires = {
        stage: compose(sub, f"{place}requires.{stage}.") for stage, sub in recipe.requires.items()
    }
    L.seed_everything(recipe.seed, workers=True, verbose=False)
    task = TASKS.build(recipe.cfg["task"], f"{place}task")
    if not isinstance(task, Task):
        raise RecipeError(f"task/{recipe.task_name} is not a zoo.tasks.Task")
    if task.monitor_mode not in ("min", "max"):
        raise RecipeError(
            f"task/{recipe.task_name} declares monitor_mode {task.monitor_mode!r}; "
            "a task's monitor_mode is 'min' or 'max'"
        )
    datamodule = stage_datamodule(recipe, task, place)
    type(task).check_datamodule_class(type(datamodule), recipe.task_name)
    task.check_compatible(datamodule)
    task.check_requirements(set(recipe.requires))
    trainer_cfg = dict(recipe.cfg.get("trainer") or {})
    for key in _ZOO_TRAINER_ARGS:
        if key in trainer_cfg:
            raise RecipeError(
                f"{place}trainer.{key} is set by zoo; use the recipe's `logger:` section or "
                "remove it"
            )
    trainer_kwargs = check_arguments(L.Trainer, trainer_cfg, "lightning.Trainer", f"{place}trainer")
    task.recipe_yaml = recipe.to_yaml()
    task.run_hash = recipe.hash
    task.seed = recipe.seed
    return Composition(recipe, task, datamodule, trainer_kwargs, requires)


def stage_datamodule(recipe: Recipe, task: Task, place: str = "") -> L.LightningDataModule:
    """The recipe's datamodule, with the task's own batch size when it has one (a stage may
    share its data node with another stage through a link and still batch differently)."""
    datamodule = DATAMODULES.build(recipe.cfg["data"], f"{place}data")
    if getattr(task, "batch_size", None):
        datamodule.batch_size = task.batch_size
    if hasattr(datamodule, "train_seed"):
        datamodule.train_seed = recipe.seed
    return datamodule


# -- fitting --------------------------------------------------------------------------------------


def make_logger(
    recipe: Recipe, stage: str, run_dir: Path, group: str | None = None, resume: bool = False
) -> Any:
    """The recipe's ``logger``: wandb (offline unless ``WANDB_MODE`` says otherwise), csv or none.

    wandb's group is ``group`` (a sweep's name) or the recipe's name; a resumed run continues
    the wandb run of the same id."""
    if recipe.logger == "none":
        return False
    if recipe.logger == "csv":
        from lightning.pytorch.loggers import CSVLogger

        return CSVLogger(save_dir=run_dir, name="csv", version="")
    from lightning.pytorch.loggers import WandbLogger

    os.environ.setdefault("WANDB_MODE", "offline")
    os.environ.setdefault("WANDB_SILENT", "true")
    # under a wandb sweep agent the agent names the run; otherwise the run's id is its hash
    under_agent = "WANDB_SWEEP_ID" in os.environ
    return WandbLogger(
        project=os.environ.get("WANDB_PROJECT", "zoo"),
        name=f"{recipe.name}-{recipe.hash[:8]}",
        id=None if under_agent else recipe.hash,
        group=group or recipe.name,
        job_type=stage,
        save_dir=str(run_dir),
        config=recipe.cfg,
        resume="allow" if resume and not under_agent else None,
    )


@dataclass
class FitResult:
    run: RunFolder
    metrics: dict[str, Any]
    trained: bool


@dataclass
class Refit:
    """Which stages ``zoo fit --refit`` fits again: every one (``names`` is ``None``) or those
    named (by their name under ``requires:`` or their recipe's name) and the stages that require
    them; a stage shared by several others is fitted again once (:attr:`done`, by hash)."""

    names: frozenset[str] | None = frozenset()
    done: set[str] = field(default_factory=set)

    @classmethod
    def of(cls, names: Collection[str] | bool) -> Refit:
        """``True``: every stage; names: those; ``False`` or empty: none."""
        if names is True:
            return cls(None)
        return cls(frozenset(names or ()))

    def check(self, recipe: Recipe) -> None:
        """Raise :class:`~zoo.errors.UsageError` for a name that is no stage of ``recipe``."""
        stages = stage_names(recipe)
        unknown = sorted((self.names or set()) - stages)
        if unknown:
            raise UsageError(
                f"--refit {unknown[0]} names no stage of this recipe (its stages: "
                f"{', '.join(sorted(stages))})"
            )

    def wants(self, recipe: Recipe, stage: str | None = None) -> bool:
        """Whether this stage is to be fitted again (and has not been yet in this fit): it is
        named, or it requires a named stage (it trained on that stage's old weights)."""
        return self._named(recipe, stage) and recipe.hash not in self.done

    def _named(self, recipe: Recipe, stage: str | None) -> bool:
        if self.names is None or recipe.name in self.names or stage in self.names:
            return True
        return any(self._named(sub, name) for name, sub in recipe.requires.items())


def stage_names(recipe: Recipe) -> set[str]:
    """Every name a stage of ``recipe`` goes by: its recipe's name and, for a required one, its
    name under ``requires:``, all the way down."""
    names = {recipe.name}
    for stage, sub in recipe.requires.items():
        names |= {stage, *stage_names(sub)}
    return names


def stale_reason(run: RunFolder, comp: Composition) -> str | None:
    """Why a finished run of ``comp``'s recipe must not be reused (``None``: it may): the data
    it recorded reading (``data.json``) is not the data the recipe reads now."""
    from zoo.data.cache import identity_change

    recorded = run.data_record()
    current = data_identity(comp.datamodule)
    if recorded is None or current is None:
        return None
    return identity_change(recorded, current)


def data_identity(datamodule: Any) -> dict[str, Any] | None:
    """What a run records of its data (a datamodule without ``data_identity``: nothing)."""
    identity = getattr(datamodule, "data_identity", None)
    return identity() if callable(identity) else None


def fit(
    recipe: Recipe,
    fresh: bool = False,
    echo: Callable[[str], None] = log.info,
    composition: Composition | None = None,
    group: str | None = None,
    refit: Collection[str] | bool | Refit = (),
) -> FitResult:
    """Fit ``recipe``'s required stages (or reuse them) and then the recipe itself.

    A finished run of the same resolved recipe is reported instead of trained again, and an
    unfinished one with a checkpoint is resumed from it, unless ``fresh``; ``fresh`` applies to
    this stage only, never to reused required stages. A finished run whose data changed since
    (its generator or format version, its cache entry's contents: :func:`stale_reason`) is
    fitted again, with one line saying why. ``refit`` fits again every stage (``True``) or the
    named ones (their names under ``requires:`` or their recipes' names), required stages
    included. ``group`` names the wandb group of every run fitted here (default: each
    recipe's name).

    Before anything runs, a fit of several stages says which it fits and which it reuses; each
    fitted stage starts with ``stage i/n: name`` and the time left (:mod:`zoo.progress`), and
    the end lists each stage's time.

    Under several processes (Lightning's DDP, torchrun, SLURM) every process runs this; only
    the first (global rank 0) writes or deletes anything in the run folder.
    """
    with launcher_environment_restored():  # Lightning's launcher leaves its variables behind
        comp = composition or compose(recipe)  # every problem surfaces before any write
        if not isinstance(refit, Refit):
            refit = Refit.of(refit)
            refit.check(recipe)
        primary = is_primary_process()
        plan = plan_fit(recipe, comp, refit, fresh, echo if primary else _silent)
        if len(plan.stages) > 1:
            plan.announce()
        result = _fit(recipe, fresh, echo, comp, group, refit, plan)
        if primary and plan.to_fit and len(plan.stages) > 1:
            for line in plan.summary():
                echo(line)
        return result


def _silent(line: str) -> None:
    """The echo of a process that is not the first: it says nothing of the plan."""


@dataclass(frozen=True)
class Decision:
    """Whether a stage is reused or fitted, and the line that says which and why."""

    reuse: RunFolder | None
    line: str
    fresh: bool = False


def own_decision(recipe: Recipe, comp: Composition, refit: Refit, fresh: bool) -> Decision:
    """For the recipe being fitted: reuse its finished run, unless ``fresh``, ``--refit`` names
    it, or its data changed since (then fit it again, ``fresh``)."""
    run = RunFolder.of(recipe)
    fresh = fresh or refit.wants(recipe)
    if run.finished and not fresh:
        stale = stale_reason(run, comp)
        if stale is None:
            return Decision(run, f"{recipe.name}: already finished in {run.path} (use --fresh "
                            "to train again)")  # fmt: skip
        return Decision(None, f"{recipe.name}: the finished run in {run.path} is stale, "
                        f"{stale}; fitting it again", fresh=True)  # fmt: skip
    return Decision(None, "", fresh)


def required_decision(stage: str, sub: Recipe, comp: Composition, refit: Refit) -> Decision:
    """For a required stage: reuse a finished run of its hash (under any recipe name), unless
    ``--refit`` wants it or its data changed since; else fit it (``fresh`` when refitted)."""
    found = find_finished_run(sub.hash)
    stale = None if found is None else stale_reason(found, comp)
    again = refit.wants(sub, stage)
    if found is not None and stale is None and not again:
        return Decision(
            found, f"requires.{stage}: reusing {sub.name} run {sub.hash} ({found.path})"
        )
    if again:
        named = refit.names is None or {stage, sub.name} & refit.names
        why = ("--refit names it" if refit.names else "--refit") if named else (
            "it requires a stage --refit names")  # fmt: skip
        return Decision(None, f"requires.{stage}: fitting {sub.name} again ({why})", fresh=True)
    if stale is not None:
        return Decision(None, f"requires.{stage}: the finished {sub.name} run {found.path} is "
                        f"stale, {stale}; fitting it again", fresh=True)  # fmt: skip
    return Decision(None, f"requires.{stage}: no finished {sub.name} run with hash {sub.hash}; "
                    "fitting it first")  # fmt: skip


def plan_fit(
    recipe: Recipe,
    comp: Composition,
    refit: Refit,
    fresh: bool = False,
    echo: Callable[[str], None] = log.info,
) -> FitPlan:
    """The stages a fit of ``recipe`` will fit and reuse, in the order it runs them, by the same
    decisions as the fit itself (:func:`own_decision`, :func:`required_decision`); a stage
    required twice is fitted once. Each stage to fit carries its recorded time
    (:func:`zoo.progress.recorded_time`) and whether it prepares its data. Writes nothing."""
    refit = Refit(refit.names, set(refit.done))  # what the fit will have done, simulated
    stages: list[PlannedStage] = []
    fitted: set[str] = set()
    prepared: set[Path] = set()

    def add_fit(place: str, recipe: Recipe, comp: Composition) -> None:
        entry = data_entry(comp.datamodule)
        ready = entry is not None and (entry.folder in prepared or entry.complete)
        if entry is not None:
            prepared.add(entry.folder)
        recorded = recorded_time(recipe.name, recipe.hash)
        stages.append(PlannedStage(place, recipe.name, recipe.hash, True, "", recorded, not ready))
        fitted.add(recipe.hash)
        refit.done.add(recipe.hash)

    def visit(place: str, recipe: Recipe, comp: Composition, fresh: bool) -> None:
        own = own_decision(recipe, comp, refit, fresh)
        if own.reuse is not None:
            stages.append(PlannedStage(place, recipe.name, recipe.hash, False, str(own.reuse.path)))
            return
        for stage, sub in recipe.requires.items():
            where = f"{place}.requires.{stage}".lstrip(".")
            if sub.hash in fitted:
                continue  # fitted earlier in this plan: reused then, listed once
            decision = required_decision(stage, sub, comp.requires[stage], refit)
            if decision.reuse is not None:
                stages.append(
                    PlannedStage(where, sub.name, sub.hash, False, str(decision.reuse.path))
                )
            else:
                visit(where, sub, comp.requires[stage], decision.fresh)
        add_fit(place, recipe, comp)

    visit("", recipe, comp, fresh)
    return FitPlan(stages, echo)


def data_entry(datamodule: Any) -> CacheFolder | None:
    """The cache entry a datamodule prepares its data into (``None``: it has none)."""
    if not isinstance(getattr(type(datamodule), "cache", None), property):
        return None
    try:
        cache = datamodule.cache
    except (AttributeError, NotImplementedError, ZooError):
        return None
    return cache if isinstance(cache, CacheFolder) else None


def _fit(
    recipe: Recipe,
    fresh: bool,
    echo: Callable[[str], None],
    comp: Composition,
    group: str | None,
    refit: Refit,
    plan: FitPlan,
) -> FitResult:
    run = RunFolder.of(recipe)
    own = own_decision(recipe, comp, refit, fresh)
    if own.reuse is not None:
        echo(own.line)
        return FitResult(run, run.metrics(), trained=False)
    if own.line:
        echo(own.line)
    fresh = own.fresh
    checkpoints = {}
    for stage, sub in recipe.requires.items():
        decision = required_decision(stage, sub, comp.requires[stage], refit)
        echo(decision.line)
        found = decision.reuse
        if found is None:
            found = _fit(sub, decision.fresh, echo, comp.requires[stage], group, refit, plan).run
        checkpoints[stage] = found.best_checkpoint
    refit.done.add(recipe.hash)
    if not is_primary_process():  # rank 0 decided for this run before these processes began
        resume = None if fresh else run.resume_point()
        return _train(comp, run, checkpoints, echo, group, resume, plan)
    make_writable_folder(run.path.parent)
    with RunLock(run.lock_file):
        if run.finished and not fresh:  # another process finished it since the check above
            return FitResult(run, run.metrics(), trained=False)
        resume = None if fresh else run.resume_point()
        for partial in run.checkpoint_dir.glob(".*.tmp-*"):  # saves cut short by a kill
            partial.unlink()
        if resume is not None:
            echo(
                f"{recipe.name}: resuming the unfinished run in {run.path} from "
                f"{resume.checkpoint.name} (step {resume.step})"
            )
        elif run.path.exists():
            reason = "--fresh" if fresh else "an unfinished run without a checkpoint"
            echo(f"{recipe.name}: starting {run.path} over ({reason})")
            shutil.rmtree(run.path)
        return _train(comp, run, checkpoints, echo, group, resume, plan)


def is_primary_process() -> bool:
    """Whether this is global rank 0 (always, without a distributed launcher): the process that
    writes run folders."""
    from lightning.pytorch.utilities.rank_zero import rank_zero_only

    return getattr(rank_zero_only, "rank", 0) == 0


def make_writable_folder(folder: Path) -> None:
    """Create ``folder`` and check that a file can be written in it.

    Raises:
        ZooError: in one line, naming the folder and what to change.
    """
    probe = folder / f".zoo-write-test-{os.getpid()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise ZooError(
            f"cannot write the run folder {folder}: {exc.strerror or exc}; "
            "point ZOO_HOME at a writable folder"
        ) from exc


def check_room(folder: Path, task: Task, recipe: Recipe) -> None:
    """Create ``folder`` and write the recipe into it, or fail in one line: the folder cannot be
    written, or its disk has less room than three checkpoints of ``task`` need (best, last and
    the temporary file of a save; weights and two Adam moments each).

    Raises:
        ZooError: naming the folder and what to change.
    """
    make_writable_folder(folder)
    (folder / "recipe.yaml").write_text(recipe.to_yaml())
    weights = sum(p.numel() * p.element_size() for p in task.parameters())
    need = 3 * 3 * weights + MIN_FREE_BYTES
    free = shutil.disk_usage(folder).free
    if free < need:
        raise ZooError(
            f"only {free / 2**20:.0f} MiB free on the disk of {folder}; this run needs about "
            f"{need / 2**20:.0f} MiB for its checkpoints: free some space or point ZOO_HOME "
            "at another disk"
        )


#: room kept free beyond the checkpoints (logs, pictures, metrics)
MIN_FREE_BYTES = 64 * 2**20


def _train(
    comp: Composition,
    run: RunFolder,
    checkpoints: dict[str, Path],
    echo: Callable[[str], None],
    group: str | None = None,
    resume: ResumePoint | None = None,
    plan: FitPlan | None = None,
) -> FitResult:
    primary = is_primary_process()
    try:
        if primary:
            check_room(run.path, comp.task, comp.recipe)
        with quiet_lightning(comp.task):
            return _fit_and_test(comp, run, checkpoints, echo, group, resume, plan)
    except BaseException:
        if primary and run.path.exists() and not any(run.checkpoint_dir.glob("*.ckpt")):
            shutil.rmtree(run.path, ignore_errors=True)  # nothing to resume: leave no half run
        raise


def _fit_and_test(
    comp: Composition,
    run: RunFolder,
    checkpoints: dict[str, Path],
    echo: Callable[[str], None],
    group: str | None,
    resume: ResumePoint | None,
    plan: FitPlan | None = None,
) -> FitResult:
    recipe, task, datamodule = comp.recipe, comp.task, comp.datamodule
    label = plan.started(recipe.hash) if plan is not None else ""
    echo(f"{recipe.name}: training stage {task.stage} in {run.path}")
    started = time.perf_counter()
    datamodule.prepare_data()
    prepared = time.perf_counter()
    identity = data_identity(datamodule)
    if identity is not None and is_primary_process():
        write_json_atomic(run.data_file, {"data": identity})
    task.use_requirements(checkpoints)
    # training draws its own random numbers from the recipe's seed, whatever ran before it
    L.seed_everything(recipe.seed, workers=True, verbose=False)
    callbacks = FitCallbacks.of(recipe, task, run, echo, label or recipe.name)
    logger = make_logger(recipe, task.stage, run.path, group, resume=resume is not None)
    trainer = _make_trainer(comp, run, callbacks, logger)
    with watch_children(trainer):
        trainer.fit(
            task,
            datamodule=datamodule,
            ckpt_path=resume.checkpoint if resume else None,
            weights_only=True,
        )
    fitted = time.perf_counter()
    if not callbacks.best.best_model_path:  # no validation ran: the final weights are the best
        trainer.save_checkpoint(run.best_checkpoint, weights_only=False)
    elif trainer.is_global_zero:
        callbacks.best.settle()  # an older zoo's best-v1.ckpt onto best.ckpt
    trainer.strategy.barrier("best checkpoint")
    L.seed_everything(recipe.seed, workers=True, verbose=False)  # as `zoo eval` does
    with watch_children(trainer):
        results = trainer.test(
            task,
            datamodule=datamodule,
            ckpt_path=str(run.best_checkpoint),
            verbose=False,
            weights_only=True,
        )
    tested = time.perf_counter()
    values = _flatten(results)
    metrics = {
        **run_info(recipe.name, task, recipe.hash, run.best_checkpoint),
        "group": group or recipe.name,
        "steps": trainer.global_step,
        "seeds": recorded_seeds(recipe),
        "resumed_from_step": resume.step if resume else None,
        "skipped_batches": callbacks.guard.skipped,
        "validation_curve": curve_summary(callbacks.curve.path, task.monitor),
        "processes": trainer.world_size,
        "wall_time_s": {
            "prepare": round(prepared - started, 2),
            "fit": round(fitted - prepared, 2),
            "test": round(tested - fitted, 2),
        },
        "metrics": values,
    }
    _finish_logging(trainer, recipe, values)
    if plan is not None:
        plan.finished(recipe.hash, metrics["wall_time_s"])
    if trainer.is_global_zero:
        write_json_atomic(run.metrics_file, metrics)
        curve = metrics["validation_curve"]
        if curve and curve["late_change"] is not None:
            share = f"{curve['late_fraction']:.0%}"
            trend = curve.get("late_trend")
            mean = "" if trend is None else f", its mean {trend:+.4f} against the {share} before"
            echo(
                f"{recipe.name}: {curve['monitor']} moved {curve['late_change']:.4f} over the "
                f"last {share} of training{mean} ({CURVE_FILE})"
            )
        echo(f"{recipe.name}: finished in {run.path}")
    return FitResult(run, metrics, trained=True)


@dataclass
class FitCallbacks:
    """The callbacks zoo adds to every fit (Lightning moves the checkpoint callbacks last)."""

    best: BestCheckpoint
    last: ModelCheckpoint
    guard: NonFiniteLoss
    summary: EpochSummary
    seed: int
    clock: StageClock
    curve: ValidationCurve

    @classmethod
    def of(
        cls,
        recipe: Recipe,
        task: Task,
        run: RunFolder,
        echo: Callable[[str], None],
        label: str = "",
    ) -> FitCallbacks:
        """``best.ckpt`` by the task's monitor and mode, ``last.ckpt`` every
        ``checkpoint_every`` steps, the step seeds, one step a batch, a logging interval no
        longer than an epoch, the non-finite loss guard, the summary line, the stage's clock
        (``label``: how its lines begin), the validation curve (``validation.csv``) and the
        evaluation's pictures."""
        best = BestCheckpoint(run.checkpoint_dir, task.monitor, task.monitor_mode)
        every = int(recipe.cfg.get("checkpoint_every", 100))
        last = ModelCheckpoint(
            dirpath=run.checkpoint_dir,
            filename="last",
            save_top_k=1,
            enable_version_counter=False,
            every_n_train_steps=every or None,
            save_on_train_epoch_end=True,
        )
        guard = NonFiniteLoss(
            str(recipe.cfg.get("nonfinite_loss", "stop")),
            last_checkpoint=lambda: run.last_checkpoint if run.last_checkpoint.is_file() else None,
        )
        summary = EpochSummary(task.summary_keys, echo)
        clock = StageClock(label or recipe.name, echo)
        curve = ValidationCurve(run.path / CURVE_FILE)
        return cls(best, last, guard, summary, recipe.seed, clock, curve)

    def all(self) -> list[L.Callback]:
        return [
            self.best,
            self.last,
            StepSeed(self.seed),
            OneStepPerBatch(),
            LogIntervalWithinEpoch(),
            self.guard,
            self.summary,
            self.clock,
            self.curve,
            Pictures(),
        ]


def _make_trainer(
    comp: Composition, run: RunFolder, callbacks: FitCallbacks, logger: Any
) -> L.Trainer:
    """The Trainer of a fit: the recipe's ``trainer:`` arguments and zoo's callbacks, logger and
    atomic checkpoint files; a refused argument is a :class:`~zoo.errors.RecipeError`."""
    trainer_kwargs = dict(comp.trainer_kwargs)
    plugins = list(trainer_kwargs.pop("plugins", None) or [])
    try:
        return L.Trainer(
            default_root_dir=run.path,
            logger=logger,
            callbacks=callbacks.all(),
            plugins=[AtomicCheckpointIO(), *plugins],
            **trainer_kwargs,
        )
    except (ValueError, TypeError, MisconfigurationException) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecipeError(f"trainer: {first}") from exc


def _finish_logging(trainer: L.Trainer, recipe: Recipe, values: dict[str, float]) -> None:
    """Log the final metrics as ``final/<key>`` and close the logger."""
    if not trainer.logger:
        return
    trainer.logger.log_metrics(
        {f"final/{k}": v for k, v in values.items()}, step=trainer.global_step
    )
    trainer.logger.finalize("success")
    if recipe.logger == "wandb" and trainer.is_global_zero:
        trainer.logger.experiment.finish()


def recorded_seeds(recipe: Recipe) -> dict[str, Any]:
    """Where each random choice of a run comes from, for ``metrics.json``."""
    return {
        "data": recipe.cfg["data"].get("seed", 0),
        "init": recipe.seed,
        "training_order": recipe.seed,
        "training_step": f"step_seed({recipe.seed}, epoch, batch, rank)",
        "evaluation": recipe.seed,
    }


def _flatten(results: list[dict[str, Any]]) -> dict[str, float]:
    return {k: float(v) for result in results for k, v in result.items()}


def run_info(name: str, task: Task, run_hash: str | None, checkpoint: Path) -> dict[str, Any]:
    """The head of a ``metrics.json``: what ran, and how ``zoo compare`` reads its metrics
    (``row``: the task's own row of ``split/row/metric`` keys; ``variant_rows``: the rows made
    from its own outputs; ``higher_is_better`` by metric)."""
    return {
        "recipe": name,
        "stage": task.stage,
        "hash": run_hash,
        "checkpoint": str(checkpoint),
        "row": task.row_name,
        "variant_rows": list(task.variant_rows()),
        "higher_is_better": dict(task.higher_is_better),
    }


#: Trainer settings that ``zoo eval`` takes from the recipe, and that its command line may change
EVAL_TRAINER_KEYS = ("accelerator", "devices", "strategy", "num_nodes", "precision")


def evaluation_checkpoints(recipe: Recipe, stages: list[str], checkpoint: Path) -> dict[str, Path]:
    """The best checkpoints of the required ``stages`` that evaluating ``checkpoint`` needs
    (a compared model), found by their hash: under ``$ZOO_HOME``, else in the runs folder that
    holds ``checkpoint`` (``<runs>/<recipe>/<hash>/checkpoints/<file>``).

    Raises:
        UsageError: a stage has no finished run in either place, naming it and what to do.
    """
    here = Path(checkpoint).resolve()
    roots = [None, here.parents[3]] if len(here.parents) > 3 else [None]
    found = {}
    for stage in stages:
        sub = recipe.requires[stage]
        run = next((r for root in roots if (r := find_finished_run(sub.hash, root))), None)
        if run is None:
            raise UsageError(
                f"{checkpoint} is evaluated beside its requires.{stage} stage ({sub.name}, hash "
                f"{sub.hash}), which has no finished run under {runs_root()} nor beside the "
                "checkpoint: point ZOO_HOME at the home it was fitted in, or fit it (zoo fit "
                f"with the recipe of {stage})"
            )
        found[stage] = run.best_checkpoint
    return found


def evaluate_checkpoint(
    path: Path,
    task_settings: dict[str, Any] | None = None,
    trainer_settings: dict[str, Any] | None = None,
    splits: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Test a checkpoint on its recipe's evaluation splits (``splits``: these instead, such as
    ``("val", "ood_val")`` to choose a setting on); the metrics in ``metrics.json``'s form.

    ``task_settings`` change evaluation settings of the task first (``{"sample_steps": 5}``);
    they are recorded under ``"settings"``. ``trainer_settings`` change where it runs
    (``{"devices": 1}``; keys of :data:`EVAL_TRAINER_KEYS`), by default as the recipe trained.

    Raises:
        UsageError: the file is missing, unreadable or not a zoo checkpoint, or a trainer
            setting is not one of :data:`EVAL_TRAINER_KEYS`.
    """
    from zoo.checkpoint import load

    unknown = sorted(set(trainer_settings or {}) - set(EVAL_TRAINER_KEYS))
    if unknown:
        raise UsageError(
            f"trainer.{unknown[0]} cannot change an evaluation; use {', '.join(EVAL_TRAINER_KEYS)}"
        )
    info = read_checkpoint(path)["zoo"]
    task = load(path, task_settings)
    recipe = Recipe.from_yaml(info["recipe"])
    needed = task.evaluation_requirements()
    if needed:
        task.use_evaluation_requirements(evaluation_checkpoints(recipe, needed, Path(path)))
    datamodule = stage_datamodule(recipe, task)
    if splits:
        if not hasattr(datamodule, "evaluate_on"):
            raise UsageError(
                f"{type(datamodule).__name__} evaluates the splits it chooses; drop --split"
            )
        datamodule.evaluate_on = tuple(splits)
    trained_on = recipe.cfg.get("trainer") or {}
    trainer_kwargs = {k: v for k, v in trained_on.items() if k in EVAL_TRAINER_KEYS}
    trainer_kwargs.update(trainer_settings or {})
    with quiet_lightning(task):
        trainer = L.Trainer(
            logger=False,
            enable_checkpointing=False,
            enable_model_summary=False,
            default_root_dir=Path(path).resolve().parent.parent,  # the run folder: pictures
            callbacks=[Pictures()],
            **trainer_kwargs,
        )
        L.seed_everything(recipe.seed, workers=True, verbose=False)
        started = time.perf_counter()
        with watch_children(trainer), launcher_environment_restored():
            results = trainer.test(task, datamodule=datamodule, verbose=False)
    return {
        **run_info(recipe.name, task, info.get("hash"), Path(path)),
        "settings": dict(task_settings or {}),
        **({"splits": list(splits)} if splits else {}),
        "processes": trainer.world_size,
        "wall_time_s": {"test": round(time.perf_counter() - started, 2)},
        "metrics": _flatten(results),
    }
