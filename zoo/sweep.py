"""Sweeps: a grid of overrides over a base recipe, run point by point, resumable.

A sweep file (``recipes/sweeps/*.yaml``)::

    description: Table I of shape from grasp, VAE variants
    name: table1_vae                     # the state's and wandb group's name (default: the stem)
    recipe: ../vae_occupancy.yaml        # the base recipe, relative to this file
    set: {trainer.max_steps: 1200}       # settings of every point (dotted keys)
    points:                              # rows of the table: a label and its settings
      - {label: "pos enc: none", set: {task.vae.encoding: {name: none}}}
      - {label: "default", seeds: [0, 1, 2]}  # this row alone over seeds (its spread for scale)
      - {label: "bottleneck = 64", set: {task.vae.latent_dim: 64}}
      - {label: "4-layer", recipe: ../seed000/table1/vae_4layer.yaml}  # a row's own recipe
    grid:                                # a cartesian product over every point (optional)
      task.lr: [1.0e-3, 3.0e-4]
    seeds: [0, 1, 2]                     # repeats over the recipe's seed (optional)
    evaluate:                            # evaluation-only task settings (optional): each
      sample_steps: [1, 10, 100]         # listed value re-evaluates the trained checkpoint,
      baselines: false                   # a single value applies to every evaluation
    evaluate_splits: [val, ood_val]      # where the evaluations run (default: the reported
                                         # test and ood_test); a sweep that chooses a setting
                                         # names val, and alone evaluates every point there

Each point is an ordinary ``zoo fit`` of the base recipe with the point's overrides: a point
whose resolved recipe already has a finished run (same hash) is skipped, so shared stages (the
VAE of every Table III row) are fitted once, and a sweep stopped at any moment picks up where it
was when started again. A point that fails is recorded as failed, with its error, and the rest
go on. The sweep's state (``$ZOO_HOME/sweeps/<name>/state.json``) says which run holds each
point; ``zoo compare`` reads it. wandb groups every run of a sweep under the sweep's name.
"""

from __future__ import annotations

import difflib
import itertools
import json
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from zoo.data.split_data import SPLITS
from zoo.errors import RecipeError
from zoo.paths import zoo_home
from zoo.progress import format_duration, recorded_time, sweep_time_left
from zoo.recipe import SECTIONS, Recipe, accepts_key, find_recipe_file, load_recipe, read_yaml
from zoo.run_folder import RunFolder, write_json_atomic
from zoo.runs import evaluate_checkpoint, fit

log = logging.getLogger("zoo")

_SWEEP_KEYS = (
    "name", "description", "recipe", "set", "points", "grid", "seeds", "evaluate",
    "evaluate_splits",
)  # fmt: skip


@dataclass
class Evaluation:
    """One evaluation-only setting of a point's trained checkpoint."""

    settings: dict[str, Any]
    file: str
    status: str = "pending"
    error: str | None = None
    #: the splits evaluated (``None``: the recipe's reported ones)
    splits: list[str] | None = None


@dataclass
class SweepPoint:
    """One run of a sweep: its row label, its overrides and what became of it."""

    label: str
    overrides: list[str]
    seed: int | None = None
    hash: str = ""
    run: str = ""
    status: str = "pending"  # pending | finished | failed
    error: str | None = None
    evaluations: list[Evaluation] = field(default_factory=list)


@dataclass
class Sweep:
    """A parsed sweep file: its points, each with its resolved recipe."""

    name: str
    path: Path
    recipe_path: Path
    points: list[SweepPoint]
    recipes: list[Recipe]
    evaluate: dict[str, list[Any]]
    description: str = ""
    #: the splits the evaluations run on (``None``: the recipe's reported ones)
    evaluate_splits: list[str] | None = None

    @property
    def state_file(self) -> Path:
        return zoo_home() / "sweeps" / self.name / "state.json"

    def write_state(self) -> None:
        self.state_file.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(
            self.state_file,
            {
                "sweep": self.name,
                "file": str(self.path),
                "recipe": str(self.recipe_path),
                "description": self.description,
                "evaluate": self.evaluate,
                "evaluate_splits": self.evaluate_splits,
                "points": [asdict(p) for p in self.points],
            },
        )


def _override(key: str, value: Any) -> str:
    """A dotted override whose value OmegaConf reads back as ``value`` (JSON is YAML)."""
    return f"{key}={json.dumps(OmegaConf.to_container(value) if OmegaConf.is_config(value) else value)}"


def _has_key(cfg: Mapping[str, Any], key: str) -> bool:
    node: Any = cfg
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def _keys(cfg: Mapping[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in cfg.items():
        out.append(prefix + str(k))
        if isinstance(v, Mapping):
            out += _keys(v, f"{prefix}{k}.")
    return out


def _check_settings(settings: Mapping[str, Any], base: Recipe, where: str, file: Path) -> list[str]:
    """Overrides for ``settings``; every key must exist in the base recipe, be an argument of
    the component that holds it (a default the recipe does not write), or lie under a node that
    an earlier setting of the same point replaced."""
    out, replaced = [], []
    for key, value in settings.items():
        key = str(key)
        known = (
            _has_key(base.cfg, key)
            or accepts_key(base.cfg, key)
            or _trainer_takes(key)
            or key in SECTIONS  # top-level settings with defaults: seed, checkpoint_every, ...
        )
        if not known and not any(key.startswith(r + ".") for r in replaced):
            close = difflib.get_close_matches(key, _keys(base.cfg), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise RecipeError(
                f"{file}: {where}: {key!r} is not a key of the base recipe {base.path}{hint}"
            )
        replaced.append(key)
        out.append(_override(key, value))
    return out


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and resolve every point's recipe; nothing runs, nothing is written.

    Raises:
        RecipeError: an unknown section, an empty grid, an override key that the base recipe
            lacks, or a point whose recipe does not resolve; the message names the place.
    """
    file = Path(path)
    if not file.is_file():
        raise RecipeError(f"sweep file not found: {file}")
    raw = OmegaConf.to_container(read_yaml(file), resolve=False)
    if not isinstance(raw, dict) or "recipe" not in raw:
        raise RecipeError(f"{file}: a sweep names its base recipe: `recipe: <path>`")
    unknown = sorted(set(raw) - set(_SWEEP_KEYS))
    if unknown:
        raise RecipeError(
            f"{file}: unknown sweep key {unknown[0]!r}; valid keys: {', '.join(_SWEEP_KEYS)}"
        )
    recipe_path = find_recipe_file(Path(raw["recipe"]), file.parent)
    base = load_recipe(recipe_path)
    bases: dict[Path, Recipe] = {recipe_path: base}
    grid = raw.get("grid")
    if grid is not None and (
        not isinstance(grid, dict) or not grid or any(not v for v in grid.values())
    ):
        raise RecipeError(f"{file}: grid: is empty; give each key a non-empty list of values")
    grid = grid or {}
    for key, values in grid.items():
        if not isinstance(values, list):
            raise RecipeError(f"{file}: grid.{key} must be a list of values")
    points_raw = raw.get("points")
    if points_raw is not None and not points_raw:
        raise RecipeError(f"{file}: points: is empty; list the rows or leave the key out")
    if points_raw is None and not grid:
        raise RecipeError(f"{file}: the sweep has no points: give `points:` or `grid:`")
    named_points = points_raw is not None  # a grid alone labels its points by its values
    points_raw = points_raw or [{"label": base.name}]
    seeds = raw.get("seeds")
    if seeds is not None and (not isinstance(seeds, list) or not seeds):
        raise RecipeError(f"{file}: seeds: must be a non-empty list of integers")
    evaluate = raw.get("evaluate") or {}
    if not isinstance(evaluate, dict) or any(v == [] for v in evaluate.values()):
        raise RecipeError(
            f"{file}: evaluate: maps task settings to values (a list: one evaluation each)"
        )
    for key in evaluate:
        if not _has_key(base.cfg, f"task.{key}") and not accepts_key(base.cfg, f"task.{key}"):
            raise RecipeError(f"{file}: evaluate.{key}: task/{base.task_name} has no such setting")
    splits = raw.get("evaluate_splits")
    if splits is not None and (
        not isinstance(splits, list) or not splits or set(splits) - set(SPLITS)
    ):
        raise RecipeError(
            f"{file}: evaluate_splits: must list splits of {', '.join(SPLITS)}, got {splits!r}"
        )

    points: list[SweepPoint] = []
    recipes: list[Recipe] = []
    for i, spec in enumerate(points_raw):
        if not isinstance(spec, dict) or set(spec) - {"label", "recipe", "set", "seeds"}:
            raise RecipeError(
                f"{file}: points[{i}] must be {{label: ..., recipe: <optional path>, set: {{...}}, "
                "seeds: <optional list>}"
            )
        point_seeds = spec.get("seeds", seeds)
        if point_seeds is not None and (not isinstance(point_seeds, list) or not point_seeds):
            raise RecipeError(f"{file}: points[{i}].seeds: must be a non-empty list of integers")
        label = str(spec.get("label", f"point {i}"))
        point_path = recipe_path
        if spec.get("recipe"):
            point_path = find_recipe_file(Path(spec["recipe"]), file.parent)
            if point_path not in bases:
                bases[point_path] = load_recipe(point_path)
        point_base = bases[point_path]
        common = _check_settings(raw.get("set") or {}, point_base, "set", file)
        own = _check_settings(spec.get("set") or {}, point_base, f"points[{i}] ({label})", file)
        for combo in itertools.product(*grid.values()) if grid else [()]:
            values = dict(zip(grid, combo, strict=True))
            grid_overrides = _check_settings(values, point_base, f"grid ({label})", file)
            row = ", ".join([label] * named_points + [f"{k}={v}" for k, v in values.items()])
            for seed in point_seeds or [None]:
                overrides = common + own + grid_overrides
                if seed is not None:
                    overrides.append(f"seed={int(seed)}")
                try:
                    recipe = load_recipe(point_path, overrides)
                except RecipeError as exc:
                    raise RecipeError(f"{file}: point {row!r}: {exc}") from exc
                point = SweepPoint(row or label, overrides, seed, recipe.hash)
                point.run = str(RunFolder.of(recipe).path)
                point.evaluations = [
                    Evaluation(s, str(Path(point.run) / "evaluations" / f"{_slug(s, splits)}.json"),
                               splits=splits)
                    for s in _products(evaluate) or ([{}] if splits else [])
                ]  # fmt: skip
                points.append(point)
                recipes.append(recipe)
    return Sweep(
        str(raw.get("name") or file.stem),
        file,
        recipe_path,
        points,
        recipes,
        evaluate,
        raw.get("description", ""),
        splits,
    )


def _trainer_takes(key: str) -> bool:
    import inspect

    import lightning as L

    parts = key.split(".")
    while parts[:1] == ["requires"] and len(parts) > 2:
        parts = parts[2:]
    return (
        len(parts) == 2
        and parts[0] == "trainer"
        and parts[1] in inspect.signature(L.Trainer).parameters
    )


def _products(evaluate: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every combination of the listed values; a single value is a setting of them all."""
    if not evaluate:
        return []
    lists = {k: v if isinstance(v, list) else [v] for k, v in evaluate.items()}
    return [dict(zip(lists, c, strict=True)) for c in itertools.product(*lists.values())]


def _slug(settings: Mapping[str, Any], splits: Sequence[str] | None = None) -> str:
    parts = [f"{k}={v}" for k, v in settings.items()]
    parts += [f"split={'+'.join(splits)}"] if splits else []
    return "_".join(parts).replace("/", "-")


def run_sweep(
    sweep: Sweep,
    fresh: bool = False,
    echo: Callable[[str], None] = log.info,
    only: Sequence[int] | None = None,
) -> Sweep:
    """Run every point not finished yet (by hash), then its evaluations; record each outcome in
    the state file as it happens. A failing point is recorded and the sweep goes on.

    ``only`` runs just those points (0-based): one machine's share, e.g. a wandb agent's (see
    :func:`wandb_sweep_config`); the others are reported as their run folders say.
    """
    bad = sorted(set(only or ()) - set(range(len(sweep.points))))
    if bad:
        raise RecipeError(
            f"sweep {sweep.name} has points 0 to {len(sweep.points) - 1}; there is no point {bad[0]}"
        )
    sweep.write_state()
    total = len(sweep.points)
    mine = [i for i in range(total) if only is None or i in only]
    took: list[float] = []  # the wall time of each point fitted in this call
    for i, (point, recipe) in enumerate(zip(sweep.points, sweep.recipes, strict=True)):
        head = f"sweep {sweep.name} [{i + 1}/{total}] {point.label}"
        run = RunFolder.of(recipe)
        if only is not None and i not in only:
            point.status = "finished" if run.finished else point.status
            continue
        if run.finished and not fresh:
            echo(f"{head}: finished before ({run.path})")
        else:
            later = [j for j in mine if j >= i]
            echo(f"{head}: fitting {recipe.name} {recipe.hash}; {mine.index(i)} done, "
                 f"{len(later)} left, {_sweep_left(sweep, later, fresh, took)}")  # fmt: skip
            started = time.perf_counter()
            try:
                fit(recipe, fresh=fresh, echo=echo, group=sweep.name)
                took.append(time.perf_counter() - started)
            except Exception as exc:  # noqa: BLE001 -- recorded, the sweep goes on
                point.status, point.error = "failed", _one_line(exc)
                echo(f"{head}: FAILED: {point.error}")
                sweep.write_state()
                continue
        point.status, point.error = "finished", None
        for ev in point.evaluations:
            _evaluate(point, ev, run, head, echo, fresh)
        sweep.write_state()
    failed = [p for p in sweep.points if p.status == "failed"]
    echo(
        f"sweep {sweep.name}: {total - len(failed)} of {total} points finished"
        + (f", {len(failed)} failed (see {sweep.state_file})" if failed else "")
    )
    return sweep


def _sweep_left(sweep: Sweep, points: Sequence[int], fresh: bool, took: list[float]) -> str:
    """The time the ``points`` left of a sweep will take, in words: each point's recorded time
    (:func:`point_time`), the points fitted so far in this call standing in for those without
    one (:func:`zoo.progress.sweep_time_left`)."""
    finished = [not fresh and RunFolder.of(sweep.recipes[j]).finished for j in points]
    times = [
        0.0 if done else point_time(sweep.recipes[j], fresh)
        for j, done in zip(points, finished, strict=True)
    ]
    left, unknown = sweep_time_left(times, took)
    if unknown == len(times):
        return "time left unknown until a point finishes (no earlier run of its recipe)"
    about = f"about {format_duration(left)} left"
    if unknown:
        return f"{about} for the points with an estimate ({unknown} without one)"
    if any(t is None for t in times):
        return f"{about} (recorded times; the others at the mean of the {len(took)} fitted so far)"
    return f"{about} (recorded times)"


def point_time(recipe: Recipe, fresh: bool = False) -> float | None:
    """The recorded time (:func:`zoo.progress.recorded_time`) of the stages a fit of ``recipe``
    will run: itself and each required stage without a finished run, counted once; ``None``
    when one of them has no recorded time."""
    from zoo.run_folder import find_finished_run

    total, seen = 0.0, set()
    pending = [recipe]
    while pending:
        stage = pending.pop()
        if stage.hash in seen:
            continue
        seen.add(stage.hash)
        if (fresh and stage is recipe) or find_finished_run(stage.hash) is None:
            recorded = recorded_time(stage.name, stage.hash)
            if recorded is None:
                return None
            total += recorded.total()
            pending += list(stage.requires.values())
    return total


def wandb_sweep_config(sweep: Sweep) -> dict[str, Any]:
    """A wandb sweep configuration whose agents run this sweep's points, one point per agent
    run (``zoo sweep FILE --point=N``): ``wandb sweep`` it once, then start ``wandb agent`` on
    every machine. Points are ``grid`` values, so each runs once; finished ones are skipped by
    hash as in ``zoo sweep``."""
    return {
        "name": sweep.name,
        "description": sweep.description or f"zoo sweep {sweep.path}",
        "program": "zoo",
        "method": "grid",
        "parameters": {"point": {"values": list(range(len(sweep.points)))}},
        "command": ["zoo", "sweep", str(sweep.path), "${args}"],
    }


def _evaluate(
    point: SweepPoint, ev: Evaluation, run: RunFolder, head: str, echo, fresh: bool
) -> None:
    out = Path(ev.file)
    if out.is_file() and not fresh:
        ev.status = "finished"
        return
    slug = _slug(ev.settings, ev.splits)
    echo(f"{head}: evaluating with {slug}")
    try:
        result = evaluate_checkpoint(run.best_checkpoint, dict(ev.settings), splits=ev.splits)
    except Exception as exc:  # noqa: BLE001 -- recorded, the sweep goes on
        ev.status, ev.error = "failed", _one_line(exc)
        echo(f"{head}: evaluation {slug} FAILED: {ev.error}")
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out, result)
    ev.status, ev.error = "finished", None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"


def read_state(name_or_file: str | Path) -> dict[str, Any]:
    """The state of a sweep, by its name or its file.

    Raises:
        RecipeError: the sweep has not been run under this ``ZOO_HOME``.
    """
    path = Path(name_or_file)
    name = path.stem
    if path.is_file():
        raw = OmegaConf.to_container(read_yaml(path), resolve=False)
        if isinstance(raw, dict) and raw.get("name"):
            name = str(raw["name"])
    state = zoo_home() / "sweeps" / name / "state.json"
    if not state.is_file():
        raise RecipeError(f"sweep {name!r} has no state in {state.parent}: run `zoo sweep` first")
    return json.loads(state.read_text())


def describe(sweep: Sweep) -> str:
    """One line per point: ``finished`` where a finished run of its hash exists under
    ``$ZOO_HOME``, ``failed`` where this call's fit of it failed, ``pending`` otherwise; then
    how many are finished and the time the others will take."""
    lines, left = [], []
    for i, (point, recipe) in enumerate(zip(sweep.points, sweep.recipes, strict=True)):
        finished = RunFolder.of(recipe).finished
        left += [] if finished else [i]
        status = "finished" if finished else "failed" if point.status == "failed" else "pending"
        lines.append(f"  {status:<9} {point.hash[:12]}  {point.label}")
    done = len(sweep.points) - len(left)
    tail = f"{done} of {len(sweep.points)} finished"
    if left:
        tail += f", {_sweep_left(sweep, left, fresh=False, took=[])}"
    return "\n".join([*lines, tail])
