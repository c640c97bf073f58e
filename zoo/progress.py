"""Where a long ``zoo fit`` or ``zoo sweep`` is: the stages it will fit and those it reuses, the
time each took before, and the time left.

A fit's plan (:class:`FitPlan`) lists its stages in the order they run, each to be fitted or
reused. A stage's *recorded time* is the ``wall_time_s`` of the newest finished run of its recipe
(the same hash first, else any run of the recipe's name, :func:`recorded_time`): the time an
earlier run took to prepare its data, fit and evaluate. The time left at the start of a stage is
the sum of the recorded times of it and of the stages after it (:meth:`FitPlan.time_left`); a
stage without a recorded time is named as unknown, and its own steps give its estimate as it
trains (:class:`zoo.callbacks.StageClock`). Reads run folders only: no torch.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from zoo.paths import runs_root

#: the parts of a run's ``wall_time_s``, in the order they run
PARTS = ("prepare", "fit", "test")


def format_duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``: a duration as a person reads it."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


@dataclass(frozen=True)
class RecordedTime:
    """What an earlier run of a recipe took, by part (seconds), and where it is written."""

    parts: Mapping[str, float]
    source: Path

    def total(self, with_prepare: bool = True) -> float:
        """The run's time, its data preparation included or not."""
        return sum(float(self.parts.get(p) or 0.0) for p in PARTS if with_prepare or p != "prepare")


def recorded_time(name: str, run_hash: str, root: Path | None = None) -> RecordedTime | None:
    """The wall times of the newest finished run of recipe ``name`` (the run with ``run_hash``
    when it is finished, else the newest of any hash), or ``None`` when it never finished."""
    folder = (root or runs_root()) / name
    same = folder / run_hash / "metrics.json"
    files = [same] if same.is_file() else sorted(
        folder.glob("*/metrics.json"), key=lambda f: f.stat().st_mtime, reverse=True
    )  # fmt: skip
    for file in files:
        try:
            parts = json.loads(file.read_text()).get("wall_time_s")
        except (OSError, ValueError, AttributeError):
            continue
        if isinstance(parts, dict) and parts:
            return RecordedTime({p: float(parts.get(p) or 0.0) for p in PARTS}, file)
    return None


@dataclass
class PlannedStage:
    """One stage of a fit: its place (``requires.vae``; ``""`` the recipe itself), its recipe's
    name and hash, whether it is fitted (else reused, from :attr:`reused_from`), and the time
    its earlier run took (``None``: none recorded)."""

    place: str
    name: str
    hash: str
    fit: bool
    reused_from: str = ""
    recorded: RecordedTime | None = None
    #: whether this stage prepares its data (none prepared yet, no earlier stage prepares it)
    prepares: bool = True
    #: this fit's own time of the stage, by part, once it finished
    took: dict[str, float] | None = None

    @property
    def label(self) -> str:
        return f"{self.place}: {self.name}" if self.place else self.name

    def expected(self) -> float | None:
        """The recorded time of this stage in this fit: its earlier run's, less the data
        preparation when the data is ready or an earlier stage prepares it."""
        return None if self.recorded is None else self.recorded.total(self.prepares)


@dataclass
class FitPlan:
    """The stages of one ``zoo fit``, in the order they run (:func:`zoo.runs.plan_fit`), and the
    lines that say where the fit is."""

    stages: list[PlannedStage]
    echo: Callable[[str], None]
    clock: Callable[[], float] = time.perf_counter
    _started: dict[str, float] = field(default_factory=dict)

    @property
    def to_fit(self) -> list[PlannedStage]:
        return [s for s in self.stages if s.fit]

    def stage(self, run_hash: str) -> PlannedStage | None:
        return next((s for s in self.to_fit if s.hash == run_hash), None)

    def time_left(self, start: int = 0) -> tuple[float, list[PlannedStage]]:
        """The sum of the recorded times of the stages to fit from the ``start``-th on, and
        those of them that have none (their time is unknown)."""
        stages = self.to_fit[start:]
        known = [s.expected() for s in stages]
        return sum(t for t in known if t is not None), [s for s in stages if s.recorded is None]

    def announce(self) -> None:
        """The plan, before anything runs: each stage, fitted or reused, with its recorded
        time, and the total."""
        fit, reused = self.to_fit, [s for s in self.stages if not s.fit]
        self.echo(f"plan: {len(fit)} stage(s) to fit, {len(reused)} reused")
        for s in self.stages:
            if s.fit:
                was = s.expected()
                note = "no earlier run" if was is None else f"took {format_duration(was)} before"
                self.echo(f"  fit    {s.label} ({s.hash}), {note}")
            else:
                self.echo(f"  reuse  {s.label} ({s.hash}) from {s.reused_from}")
        if fit:
            self.echo(f"  {self._left_words(0)}")

    def _left_words(self, start: int) -> str:
        total, unknown = self.time_left(start)
        if not unknown:
            return f"time left: about {format_duration(total)} (recorded times of earlier runs)"
        names = ", ".join(s.name for s in unknown)
        known = f"about {format_duration(total)} recorded, " if total else ""
        return f"time left: {known}unknown for {names} (no earlier run; its steps will tell)"

    def started(self, run_hash: str) -> str:
        """Say that a stage starts (``stage i/n: name``) with the time left; returns the label
        its in-stage clock prints (:class:`zoo.callbacks.StageClock`)."""
        stages = self.to_fit
        stage = self.stage(run_hash)
        if stage is None:  # fitted though the plan reused it (another process removed it)
            return ""
        i = stages.index(stage)
        self._started[run_hash] = self.clock()
        label = f"stage {i + 1}/{len(stages)}: {stage.name}"
        self.echo(f"{label} ({stage.hash}); {self._left_words(i)}")
        return label

    def finished(self, run_hash: str, took: Mapping[str, float]) -> None:
        stage = self.stage(run_hash)
        if stage is not None:
            stage.took = dict(took)

    def summary(self) -> list[str]:
        """One line per stage with this fit's time of it (by part), and the total."""
        lines, total = [], 0.0
        for s in self.stages:
            if not s.fit:
                lines.append(f"  {s.label}: reused")
            elif s.took is not None:
                took = sum(float(s.took.get(p) or 0.0) for p in PARTS)
                total += took
                parts = ", ".join(f"{p} {format_duration(s.took.get(p) or 0)}" for p in PARTS)
                lines.append(f"  {s.label}: {format_duration(took)} ({parts})")
        return ["stage times:", *lines, f"  total {format_duration(total)}"]


def sweep_time_left(left: Iterable[float | None], fitted_so_far: list[float]) -> tuple[float, int]:
    """The time left of a sweep: each point's recorded time (``None``: none), the mean of the
    points fitted so far in this sweep standing in for a point without one; returns the
    estimate and the number of points it could not estimate (none fitted yet)."""
    mean = sum(fitted_so_far) / len(fitted_so_far) if fitted_so_far else None
    total, unknown = 0.0, 0
    for t in left:
        if t is None:
            t = mean
        if t is None:
            unknown += 1
        else:
            total += t
    return total, unknown
