"""Run folders: where a run lives and what it holds, readable without torch or Lightning.

A run lives in ``$ZOO_HOME/runs/<recipe-name>/<hash>/``::

    recipe.yaml        the resolved recipe (required stages included)
    checkpoints/       best.ckpt (the best ``task.monitor``) and last.ckpt (every
                       ``checkpoint_every`` steps: what a killed run resumes from)
    validation.csv     every validation's val/ scalars by step (zoo.validation_curve)
    metrics.json       written last: its presence marks the run finished
    csv/ or wandb/     the logger's own files

and ``<hash>.lock`` beside it while a process trains it. ``zoo runs`` lists them from here.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from zoo.errors import UsageError
from zoo.paths import runs_root

if TYPE_CHECKING:
    from zoo.recipe import Recipe

log = logging.getLogger("zoo")


@dataclass(frozen=True)
class ResumePoint:
    """The checkpoint an unfinished run resumes from, and its training step."""

    checkpoint: Path
    step: int


@dataclass(frozen=True)
class RunFolder:
    """The folder of one run and what it holds."""

    path: Path

    @classmethod
    def of(cls, recipe: Recipe) -> RunFolder:
        """The folder of a recipe: ``runs/<name>/<hash>``."""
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
    def lock_file(self) -> Path:
        """``<hash>.lock`` beside the folder, held while a process trains the run."""
        return self.path.with_name(f"{self.path.name}.lock")

    @property
    def last_checkpoint(self) -> Path:
        return self.checkpoint_dir / "last.ckpt"

    @property
    def finished(self) -> bool:
        return self.metrics_file.is_file()

    @property
    def data_file(self) -> Path:
        """``data.json``: what the run recorded of the data it read
        (:meth:`zoo.data.split_data.SplitDataModule.data_identity`)."""
        return self.path / "data.json"

    def data_record(self) -> dict[str, Any] | None:
        """The recorded identity of the data the run read (``None``: a run of a datamodule
        without a cache, or one written before zoo recorded it)."""
        try:
            return json.loads(self.data_file.read_text()).get("data")
        except (OSError, ValueError, AttributeError):
            return None

    def resume_point(self) -> ResumePoint | None:
        """Where an unfinished run resumes: its ``last.ckpt`` when that can be read (``None``
        otherwise, with a warning when it exists but is damaged)."""
        if self.finished or not self.last_checkpoint.is_file():
            return None
        from zoo.checkpoint import read_checkpoint

        try:
            ckpt = read_checkpoint(self.last_checkpoint)
        except UsageError as exc:
            log.warning("%s; starting the run over", exc)
            return None
        if "loops" not in ckpt:
            log.warning("%s is not a resumable checkpoint; starting over", self.last_checkpoint)
            return None
        return ResumePoint(self.last_checkpoint, int(ckpt.get("global_step", 0)))

    def metrics(self) -> dict[str, Any]:
        return json.loads(self.metrics_file.read_text())


def find_finished_run(run_hash: str, root: Path | None = None) -> RunFolder | None:
    """A finished run with this hash under any recipe name in ``root`` (default: the runs
    folder of ``$ZOO_HOME``), or ``None``."""
    for path in sorted((root or runs_root()).glob(f"*/{run_hash}")):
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
