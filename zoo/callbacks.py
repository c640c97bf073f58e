"""What zoo adds to every Lightning fit: per-step seeds, one training step a batch, a logging
interval within an epoch, a guard against non-finite losses, atomic checkpoint files, the
one-line summary after each validation, and a clock of the time left."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback, ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO

from zoo.errors import ZooError

log = logging.getLogger("zoo")


def step_seed(seed: int, epoch: int, batch: int, rank: int) -> int:
    """The seed of one training step: a function of the recipe's seed and the step's place
    alone, so that a resumed run draws the numbers an uninterrupted one would have drawn."""
    return int(np.random.SeedSequence([seed, epoch, batch, rank]).generate_state(1)[0])


class StepSeed(Callback):
    """Seeds torch's generators before every training batch with :func:`step_seed`."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def on_train_batch_start(
        self, trainer: L.Trainer, pl_module: L.LightningModule, batch: Any, batch_idx: int
    ) -> None:
        torch.manual_seed(
            step_seed(self.seed, trainer.current_epoch, batch_idx, trainer.global_rank)
        )


class OneStepPerBatch(Callback):
    """Makes ``trainer.global_step`` count batches under manual optimization too.

    zoo's training step is one batch, whatever the number of optimizer steps taken on it (a
    GAN's critic and generator, a critic stepped ``n_critic`` times): ``trainer.max_steps``,
    ``checkpoint_every`` and ``metrics.json``'s ``steps`` count batches. Lightning counts every
    optimizer step of a manually optimized module in ``global_step``; after each batch this
    sets that count back to one more than before the batch. Automatic optimization takes one
    step a batch already and is left alone.
    """

    def __init__(self) -> None:
        self._before = 0

    @staticmethod
    def _progress(trainer: L.Trainer) -> Any:
        return trainer.fit_loop.epoch_loop.manual_optimization.optim_step_progress

    def on_train_batch_start(
        self, trainer: L.Trainer, pl_module: L.LightningModule, batch: Any, batch_idx: int
    ) -> None:
        if not pl_module.automatic_optimization:
            self._before = self._progress(trainer).total.completed

    def on_train_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
    ) -> None:
        if pl_module.automatic_optimization:
            return
        progress = self._progress(trainer)
        taken = progress.total.completed - self._before
        for tracker in (progress.total, progress.current):
            tracker.ready -= taken - 1
            tracker.completed -= taken - 1


class LogIntervalWithinEpoch(Callback):
    """Logs training values at least once an epoch: lowers ``trainer.log_every_n_steps``
    (Lightning's default 50, or the recipe's) to the number of training batches an epoch of
    this process, when an epoch is shorter (Lightning would warn about it otherwise)."""

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        datamodule = trainer.datamodule
        if stage != "fit" or datamodule is None:
            return
        try:
            batches = len(datamodule.train_dataloader())
        except TypeError:  # an iterable without a length: nothing to go by
            return
        if 0 < batches < trainer.log_every_n_steps:
            trainer.log_every_n_steps = batches


class NonFiniteLossError(ZooError):
    """A training loss was NaN or infinite."""


class NonFiniteLoss(Callback):
    """Stops the run at the first NaN or infinite training loss (``mode="stop"``), naming the
    step and the last good checkpoint, or leaves such batches out of training (``"skip"``: no
    backward pass, no optimizer step).

    Under several processes the decision is shared, so that all of them stop or skip together.
    Tasks with manual optimization step inside ``training_step``; for them a bad loss stops the
    run in either mode.
    """

    def __init__(self, mode: str, last_checkpoint: Callable[[], Path | None]) -> None:
        self.mode = mode
        self.last_checkpoint = last_checkpoint
        self.skipped = 0

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        step = pl_module.training_step

        def guarded(*args: Any, **kwargs: Any) -> Any:
            at = trainer.global_step  # a manual step moves Lightning's count during the batch
            out = step(*args, **kwargs)
            loss = out.get("loss") if isinstance(out, Mapping) else out
            if not isinstance(loss, torch.Tensor):
                return out
            bad = trainer.strategy.reduce_boolean_decision(
                not bool(torch.isfinite(loss.detach()).all()), all=False
            )
            if not bad:
                return out
            if self.mode == "skip" and pl_module.automatic_optimization:
                self.skipped += 1
                log.warning(
                    "step %d: non-finite training loss %s, batch skipped (nonfinite_loss: skip)",
                    at,
                    float(loss.detach().float().mean()),
                )
                return None
            raise NonFiniteLossError(
                self._message(
                    trainer,
                    at,
                    float(loss.detach().float().mean()),
                    pl_module.automatic_optimization,
                )
            )

        pl_module.training_step = guarded  # the instance's own, removed when the fit ends

    def teardown(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        pl_module.__dict__.pop("training_step", None)

    def _message(self, trainer: L.Trainer, step: int, value: float, skippable: bool) -> str:
        last = self.last_checkpoint()
        where = (
            f"the last good checkpoint is {last} (`zoo fit` resumes from it)"
            if last is not None
            else "no checkpoint was written before it"
        )
        advice = (
            "Lower the learning rate, or set `nonfinite_loss: skip` in the recipe to skip such "
            "batches"
            if skippable
            else "Lower the learning rates (this task steps its optimizers itself, inside the "
            "batch, so `nonfinite_loss: skip` cannot leave a batch out)"
        )
        return (
            f"training loss is {value} at step {step} (epoch {trainer.current_epoch}); {where}. "
            + advice
        )


class AtomicCheckpointIO(TorchCheckpointIO):
    """Writes each checkpoint to a temporary name in its folder, then renames it: a kill during
    a save leaves the previous checkpoint, never a truncated file under the final name."""

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: str | os.PathLike, storage_options: Any = None
    ) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        with open(tmp, "wb") as f:
            torch.save(checkpoint, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)


class BestCheckpoint(ModelCheckpoint):
    """``best.ckpt`` in ``dirpath``: the weights of the best validation by ``monitor``, always
    under that one name, which ``zoo eval``, ``zoo sample`` and later stages read.

    A resumed fit knows the best it wrote before it stopped. Lightning's own state of it comes
    from ``last.ckpt``, and a ``last.ckpt`` saved at a step's end precedes that step's
    validation: it may record no best, or an older one, while ``best.ckpt`` holds a better.
    Plain Lightning then took the next validation for the first (or compared it with the
    older score), saved it as ``best-v1.ckpt`` and left ``best.ckpt`` to be tested. Here a
    resumed fit takes its best from the files: each best checkpoint records the score it
    earned, and the better of ``best.ckpt`` and the file the state tracks wins. The file is
    written in place (no version counter). A run that an older zoo resumed may track a
    ``best-v1.ckpt``; :meth:`settle` moves the winner onto ``best.ckpt`` when the fit ends.
    """

    def __init__(self, dirpath: Path, monitor: str | None, mode: str) -> None:
        super().__init__(
            dirpath=dirpath,
            filename="best",
            monitor=monitor,
            mode=mode,
            enable_version_counter=False,
        )

    @property
    def state_key(self) -> str:
        # ModelCheckpoint's own key: a run saved before this class resumes with its state
        return super().state_key.replace(type(self).__qualname__, "ModelCheckpoint", 1)

    @property
    def path(self) -> Path:
        """``<dirpath>/best.ckpt``."""
        return Path(self.dirpath) / f"best{self.FILE_EXTENSION}"

    def recorded_score(self, path: Path) -> torch.Tensor | None:
        """The score a best checkpoint at ``path`` recorded when it was written (``None``
        for a missing or unreadable file, or one that records none). Reads no weights."""
        try:
            saved = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
        except Exception:  # noqa: BLE001 -- missing or damaged: the next best replaces it
            return None
        state = saved.get("callbacks", {}).get(self.state_key) or {}
        return state.get("best_model_score")

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        # called on every process of a resumed fit only, before training: it reads, and
        # moves nothing, so that every process settles on the same best
        super().load_state_dict(state_dict)
        candidates = list(dict.fromkeys([*map(Path, self.best_k_models), self.path]))
        scored = [(p, s) for p in candidates if (s := self.recorded_score(p)) is not None]
        if not scored:
            return
        better = max if self.mode == "max" else min
        self._track(*better(scored, key=lambda item: float(item[1])))

    def settle(self) -> None:
        """Move the tracked best onto ``best.ckpt`` where it is another file (a ``best-v1.ckpt``
        of a run an older zoo resumed). Call it on one process, after training."""
        tracked = Path(self.best_model_path) if self.best_model_path else None
        if tracked is None or tracked == self.path or not tracked.is_file():
            return
        os.replace(tracked, self.path)
        self._track(self.path, self.best_model_score)

    def _track(self, path: Path, score: torch.Tensor) -> None:
        """Make ``path`` with ``score`` the one best this callback knows (``save_top_k`` 1)."""
        self.best_k_models = {str(path): score}
        self.best_model_path = self.kth_best_model_path = str(path)
        self.best_model_score = self.kth_value = score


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


class StageClock(Callback):
    """Says, every :attr:`every_s` seconds of training and of evaluation, how far the stage is
    and how long its steps so far say it has left::

        stage 1/3: vae_occupancy: step 480/2400 after 1 min 40 s, about 6 min 40 s of training left

    The estimate is the mean time of the steps (evaluation batches) done so far times those
    left; a resumed run counts from the step it resumed at. Only the first process speaks.

    Args:
        label: how each line begins (``stage i/n: name``, :meth:`zoo.progress.FitPlan.started`).
        echo: where the lines go.
        every_s: seconds between two lines (``None``: :data:`PROGRESS_EVERY_S`).
    """

    def __init__(
        self, label: str, echo: Callable[[str], None], every_s: float | None = None
    ) -> None:
        self.label = label
        self.echo = echo
        self.every_s = every_s
        self._start = self._last = 0.0
        self._first_step = 0

    def _interval(self) -> float:
        return PROGRESS_EVERY_S if self.every_s is None else self.every_s

    def _begin(self, trainer: L.Trainer, step: int) -> None:
        self._start = self._last = time.perf_counter()
        self._first_step = step

    def _tell(self, trainer: L.Trainer, done: int, total: float, what: str, unit: str) -> None:
        from zoo.progress import format_duration

        now = time.perf_counter()
        if trainer.global_rank != 0 or now - self._last < self._interval() or done <= 0:
            return
        self._last = now
        spent = now - self._start
        of = f"/{int(total)}" if total != float("inf") else ""
        left = "" if of == "" else (
            f", about {format_duration(spent / done * (total - done - self._first_step))} of "
            f"{what} left")  # fmt: skip
        self.echo(f"{self.label}: {unit} {done + self._first_step}{of} after "
                  f"{format_duration(spent)}{left}")  # fmt: skip

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._begin(trainer, trainer.global_step)

    def on_train_batch_end(self, trainer: L.Trainer, *args: Any) -> None:
        total = trainer.max_steps if trainer.max_steps > 0 else trainer.estimated_stepping_batches
        self._tell(trainer, trainer.global_step - self._first_step, total, "training", "step")

    def on_test_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._begin(trainer, 0)
        self._tested = 0

    def on_test_batch_end(self, trainer: L.Trainer, *args: Any) -> None:
        self._tested += 1
        total = sum(trainer.num_test_batches)
        self._tell(trainer, self._tested, total, "evaluation", "evaluation batch")


#: seconds between two of :class:`StageClock`'s lines
PROGRESS_EVERY_S = 60.0
