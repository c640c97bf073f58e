"""Paper-style tables from finished runs: ``zoo compare``.

Sources are run folders, sweeps (their state under ``$ZOO_HOME/sweeps``) or a wandb group (the
runs whose ``metrics.json`` names it: offline runs live in their run folders). Each run gives
one row: its own row of metrics (``split/<row>/metric`` keys, ``row`` in ``metrics.json``) or
its ``split/metric`` keys. Rows with the same label (a sweep point over several seeds) are
pooled: mean ± standard deviation over the seeds, with ``n`` in every cell. The other rows a run
reports (a flow model's baselines: the VAE reconstruction, a random training latent, the
nearest training shape) are listed once, below the models, pooled over the seeds of the first
label that has them. A ``<split>_difference`` row (the model minus a baseline, paired by item)
is each model label's own (named after it when there are several: a sweep's evaluations at
several settings each get theirs) and pools its seeds too: the mean of the seeds' differences,
with an interval that combines each seed's paired bootstrap interval (:func:`pooled_interval`).

One table per split, written as Markdown and CSV, ↑/↓ per metric (from the run's
``higher_is_better``), the best model of each column in bold, and a picture: one bar chart per
metric, or, when the rows vary along one numeric setting (``sample_steps``), the metric against
that setting, one line per model.
"""

from __future__ import annotations

import csv
import fnmatch
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zoo.errors import UsageError
from zoo.paths import runs_root
from zoo.pooled import mean_and_sd, pooled_interval
from zoo.recipe import Recipe
from zoo.validation_stats import CURVE_FILE, curve_summary

#: the row name of a paired difference: ``model_vs_<row>`` under ``<split>_difference``
DIFFERENCE_PREFIX = "model_vs_"
#: recipe keys never used as row labels
_NOT_LABELS = ("name", "description", "logger", "seed")


@dataclass
class Row:
    """One row of a table: a label and ``split -> metric -> values`` (one value per seed)."""

    label: str
    values: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    baseline: bool = False
    axis: float | None = None  # the numeric setting this row varies along, if any
    series: str = ""  # the line it belongs to in a plot along the axis

    def add(self, metrics: Mapping[str, Mapping[str, float | None]]) -> None:
        for split, values in metrics.items():
            for name, value in values.items():
                v = float("nan") if value is None else float(value)
                self.values.setdefault(split, {}).setdefault(name, []).append(v)


@dataclass
class _Result:
    """One ``metrics.json`` (a run's, or an evaluation's) with its recipe and label parts."""

    metrics: dict[str, Any]
    recipe: Recipe | None
    label: str | None = None
    axis: tuple[str, float] | None = None
    folder: Path | None = None  # the run folder it came from

    @property
    def run_id(self) -> str:
        """``<recipe>/<hash>``: the run folder it came from, under ``$ZOO_HOME/runs``."""
        return f"{self.folder.parent.name}/{self.folder.name}" if self.folder else "?"


#: the table of how far each model's monitor moved over the last fifth of its training
#: (``metrics.json``'s ``validation_curve``, :mod:`zoo.validation_stats`): "trained until flat"
CURVE_SPLIT = "val_curve"


def _curve(result: _Result) -> dict[str, Any]:
    """The run's ``validation_curve``, measured again from its ``validation.csv`` where the
    run folder holds one (so a run recorded before a measure existed has it too), else as
    ``metrics.json`` recorded it; ``{}`` for a run without a curve."""
    recorded = result.metrics.get("validation_curve") or {}
    if result.folder is None or not recorded.get("monitor"):
        return recorded
    return curve_summary(result.folder / CURVE_FILE, recorded["monitor"]) or recorded


def split_metrics(result: Mapping[str, Any]) -> tuple[dict, dict[str, dict]]:
    """``(own, others)`` of a metrics.json: own ``split -> metric -> value`` and the other rows'
    ``row -> split -> metric -> value``."""
    own_row = result.get("row")
    own: dict[str, dict[str, Any]] = {}
    others: dict[str, dict[str, dict[str, Any]]] = {}
    for key, value in result.get("metrics", {}).items():
        parts = key.split("/")
        if len(parts) == 2:
            own.setdefault(parts[0], {})[parts[1]] = value
        elif len(parts) == 3:
            split, row, metric = parts
            if row == own_row:
                own.setdefault(split, {})[metric] = value
            else:
                others.setdefault(row, {}).setdefault(split, {})[metric] = value
    return own, others


# -- sources ----------------------------------------------------------------------------------------


def _run_result(folder: Path) -> _Result:
    metrics_file = folder / "metrics.json"
    if not metrics_file.is_file():
        raise UsageError(
            f"{folder}: no metrics.json (the run is not finished, or not a run folder)"
        )
    recipe_file = folder / "recipe.yaml"
    recipe = Recipe.from_yaml(recipe_file.read_text()) if recipe_file.is_file() else None
    return _Result(json.loads(metrics_file.read_text()), recipe, folder=folder)


def _sweep_results(state: Mapping[str, Any]) -> list[_Result]:
    axis_key = _axis(state) or None
    out = []
    for point in state["points"]:
        if point["status"] != "finished":
            continue
        run = _run_result(Path(point["run"]))
        if not point["evaluations"]:
            run.label = point["label"]
            out.append(run)
        for ev in point["evaluations"]:
            if ev["status"] != "finished" or not Path(ev["file"]).is_file():
                continue
            metrics = json.loads(Path(ev["file"]).read_text())
            varied = {k: v for k, v in ev["settings"].items() if k in _varied(state)}
            rest = {k: v for k, v in varied.items() if k != axis_key}
            label = ", ".join([point["label"], *(f"{k}={v}" for k, v in varied.items())])
            result = _Result(metrics, run.recipe, label, folder=run.folder)
            if axis_key is not None:
                series = ", ".join([point["label"], *(f"{k}={v}" for k, v in rest.items())])
                result.axis = (series, float(ev["settings"][axis_key]))
            out.append(result)
    return out


def _varied(state: Mapping[str, Any]) -> list[str]:
    """The evaluation settings of a sweep that take several values."""
    return [k for k, v in (state.get("evaluate") or {}).items() if isinstance(v, list)]


def _axis(state: Mapping[str, Any]) -> str:
    """The sweep's one numeric evaluation setting that varies (``sample_steps``), or ``""``."""
    evaluate = state.get("evaluate") or {}
    numeric = [
        k
        for k in _varied(state)
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in evaluate[k])
    ]
    return numeric[0] if len(numeric) == 1 else ""


def collect(sources: Sequence[str | Path], group: str | None = None) -> tuple[list[_Result], str]:
    """The results of run folders, sweeps (a sweep file or name) and a wandb group, and the
    name of the numeric axis (``""`` if none).

    Raises:
        UsageError: a source that is neither a run folder nor a sweep that has been run.
    """
    from zoo.sweep import read_state

    results: list[_Result] = []
    axis = ""
    for source in sources:
        path = Path(source)
        if path.is_dir() and (path / "recipe.yaml").is_file():
            results.append(_run_result(path))
            continue
        try:
            state = read_state(path)
        except Exception as exc:
            raise UsageError(
                f"{source}: not a run folder nor a sweep that has been run ({exc})"
            ) from exc
        axis = axis or _axis(state)
        results += _sweep_results(state)
    if group is not None:
        found = []
        for metrics_file in sorted(runs_root().glob("*/*/metrics.json")):
            if json.loads(metrics_file.read_text()).get("group") == group:
                found.append(_run_result(metrics_file.parent))
        if not found:
            raise UsageError(f"no finished run under {runs_root()} is in the wandb group {group!r}")
        results += found
    if not results:
        raise UsageError("nothing to compare: no finished run among the sources")
    return results, axis


# -- rows -------------------------------------------------------------------------------------------


def _flatten(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in cfg.items():
        if isinstance(v, Mapping) and "name" not in v:
            out.update(_flatten(v, f"{prefix}{k}."))
        elif isinstance(v, Mapping):  # a component node: its name, then its arguments
            out[f"{prefix}{k}"] = v["name"]
            out.update(_flatten({a: b for a, b in v.items() if a != "name"}, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def difference_labels(recipes: Sequence[Recipe | None]) -> list[str]:
    """Row labels from what differs between the recipes (``task.vae.latent_dim=64``); seeds and
    names are left out, so repeats over seeds share a label."""
    flat = [
        {k: v for k, v in _flatten(r.cfg).items() if k.split(".")[-1] not in _NOT_LABELS}
        if r is not None
        else {}
        for r in recipes
    ]
    keys = sorted({k for f in flat for k in f})
    varying = [k for k in keys if len({json.dumps(f.get(k), default=str) for f in flat}) > 1]
    labels = []
    for r, f in zip(recipes, flat, strict=True):
        parts = [f"{k}={f.get(k)}" for k in varying if not k.startswith("requires.")]
        parts = parts or [f"{k}={f.get(k)}" for k in varying]
        labels.append(", ".join(parts) or (r.name if r is not None else "run"))
    return labels


def variant_rows(result: Mapping[str, Any], others: Iterable[str]) -> set[str]:
    """The rows of a metrics.json made from its model's own outputs: its ``variant_rows``, or,
    in one written before that key, the rows named after the model's (``flow_gaussian_refined``
    of ``flow_gaussian``)."""
    if "variant_rows" in result:
        return set(result["variant_rows"] or ())
    own = result.get("row")
    return {name for name in others if own and name.startswith(f"{own}_")}


def build_rows(results: Sequence[_Result]) -> tuple[list[Row], dict[str, bool]]:
    """Model rows (averaged by label) then baseline rows, and ``metric -> higher is better``."""
    directions: dict[str, bool | None] = {}
    auto = difference_labels([r.recipe for r in results])
    rows: dict[str, Row] = {}
    own_rows = {r.metrics.get("row") for r in results}
    baselines: dict[str, Row] = {}
    baseline_label: dict[str, str] = {}  # the model label whose seeds a baseline pools
    # (row name, model label): a model's own paired differences and variants (its refined
    # samples), kept with the model they belong to
    differences: dict[tuple[str, str], Row] = {}
    variants: dict[tuple[str, str], Row] = {}
    for result, fallback in zip(results, auto, strict=True):
        directions.update(result.metrics.get("higher_is_better") or {})
        own, others = split_metrics(result.metrics)
        label = result.label or fallback
        row = rows.setdefault(label, Row(label))
        row.add(own)
        curve = _curve(result)
        # how flat its training ended: the range (lower is flatter) and the mean's drift
        for measure, higher_is_better in (("late_change", False), ("late_trend", None)):
            if curve.get(measure) is not None:
                name = f"{measure} {curve['monitor']}"
                row.add({CURVE_SPLIT: {name: curve[measure]}})
                directions[name] = higher_is_better
        if result.axis is not None:
            row.series, row.axis = result.axis
        own_variants = variant_rows(result.metrics, others)
        for name, metrics in others.items():
            if name in own_rows:
                continue
            if name.startswith(DIFFERENCE_PREFIX):
                differences.setdefault((name, label), Row(name, baseline=True)).add(metrics)
            elif name in own_variants:
                variants.setdefault((name, label), Row(name)).add(metrics)
            elif baseline_label.setdefault(name, label) == label:
                baselines.setdefault(name, Row(f"baseline: {name}", baseline=True)).add(metrics)
    for kind, kept in (("", variants), ("difference: ", differences)):
        # a model's own rows: with several models, each row names its model
        several = len({label for _, label in kept}) > 1
        for (name, label), row in kept.items():
            row.label = f"{kind}{name}" + (f", {label}" if several else "")
    return [*rows.values(), *variants.values(), *baselines.values(), *differences.values()], (
        directions
    )


# -- tables -----------------------------------------------------------------------------------------


def _number(value: float) -> str:
    if math.isnan(value):
        return "n/a"
    if value != 0 and abs(value) < 1e-3:
        return f"{value:.2e}"
    return f"{value:.4f}"


def common_metrics(rows: Sequence[Row], split: str) -> list[str]:
    """The metrics every model row has in ``split``; in a split of baseline rows alone (a
    ``<split>_difference`` table of paired differences), every such row's."""
    models = [r for r in rows if not r.baseline and split in r.values]
    models = models or [r for r in rows if split in r.values]
    if not models:
        return []
    names = list(models[0].values[split])
    if split.endswith("_difference"):  # an interval's bounds are shown in its mean's cell
        names = [n for n in names if not n.endswith(("_low", "_high"))]
    return [n for n in names if all(n in r.values[split] for r in models)]


@dataclass
class Table:
    """One split's table: columns, rows and the best model per column."""

    split: str
    metrics: list[str]
    rows: list[Row]
    directions: dict[str, bool | None]

    def cell(self, row: Row, metric: str) -> tuple[float, float | None]:
        """Mean and standard deviation over the row's seeds (``None`` with one)."""
        return mean_and_sd(row.values.get(self.split, {}).get(metric, [float("nan")]))

    def n(self, row: Row, metric: str) -> int:
        """The seeds (runs) that the cell pools."""
        return len([v for v in row.values.get(self.split, {}).get(metric, []) if not math.isnan(v)])

    def interval(self, row: Row, metric: str) -> tuple[float, float] | None:
        """The pooled 95% interval of a paired difference (:func:`pooled_interval`), or
        ``None`` where the cell is no difference with bounds."""
        values = row.values.get(self.split, {})
        means, lows, highs = (values.get(metric + k, []) for k in ("", "_low", "_high"))
        if (
            not self.split.endswith("_difference")
            or not lows
            or not (len(means) == len(lows) == len(highs))
        ):
            return None
        _, low, high = pooled_interval(means, lows, highs)
        return low, high

    def text(self, row: Row, metric: str) -> str:
        """A cell as the Markdown shows it: ``mean ± sd [low, high] (n=k)``."""
        mean, std = self.cell(row, metric)
        text = _number(mean) + (f" ± {_number(std)}" if std is not None else "")
        bounds = self.interval(row, metric)
        if bounds is not None:
            text += f" [{_number(bounds[0])}, {_number(bounds[1])}]"
        return f"{text} (n={self.n(row, metric)})"

    def best(self, metric: str) -> str | None:
        if self.directions.get(metric) is None:  # unknown, or neither way (a measure)
            return None
        scored = [
            (self.cell(r, metric)[0], r.label)
            for r in self.rows
            if not r.baseline and not math.isnan(self.cell(r, metric)[0])
        ]
        if len(scored) < 2:
            return None
        pick = max if self.directions[metric] else min
        return pick(scored)[1]

    def header(self) -> list[str]:
        arrows = {True: " ↑", False: " ↓"}
        return [f"{m}{arrows.get(self.directions.get(m), '')}" for m in self.metrics]

    def markdown(self) -> str:
        lines = [
            f"| {self.split} | " + " | ".join(self.header()) + " |",
            "|---" * (len(self.metrics) + 1) + "|",
        ]
        best = {m: self.best(m) for m in self.metrics}
        for row in self.rows:
            cells = []
            for m in self.metrics:
                text = self.text(row, m)
                cells.append(f"**{text}**" if best[m] == row.label else text)
            label = row.label.replace("|", "\\|")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        return "\n".join(lines)


def make_tables(
    rows: Sequence[Row],
    directions: Mapping[str, bool],
    splits: Iterable[str] | None = None,
    metrics: Sequence[str] | None = None,
) -> list[Table]:
    """One table per split that every model row has, with the metrics they all have (only those
    matching one of the ``metrics`` patterns, fnmatch style, when given), then one per
    ``<split>_difference`` of paired differences. The ``val_curve`` table (how flat each
    model's training ended) is no evaluation metric and is kept whole whatever ``metrics`` say.

    Raises:
        UsageError: the runs share no metric, or none matches the patterns.
    """
    models = [r for r in rows if not r.baseline]
    all_splits = list(dict.fromkeys(s for r in models for s in r.values))
    # then the splits of baseline rows alone: the paired differences (``val_difference``)
    all_splits += [s for r in rows for s in r.values if s.endswith("_difference")]
    all_splits = list(dict.fromkeys(all_splits))
    wanted = list(splits) if splits else all_splits
    unknown = [s for s in wanted if s not in all_splits]
    if unknown:
        raise UsageError(f"split {unknown[0]!r} is in no run; splits: {', '.join(all_splits)}")
    tables = []
    for split in wanted:
        names = common_metrics(rows, split)
        if metrics and split != CURVE_SPLIT:
            shared = names
            names = [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in metrics)]
            if shared and not names:
                raise UsageError(
                    f"--metric {' '.join(metrics)} matches none of {split}'s metrics: "
                    f"{', '.join(shared)}"
                )
        differences = split.endswith("_difference")
        if names:  # a baseline row only where it has values (the differences have their own)
            kept = [r for r in rows if split in r.values or not (r.baseline or differences)]
            tables.append(Table(split, names, kept, dict(directions)))
    if not tables:
        raise UsageError("the runs have no metric in common: compare runs of the same kind of task")
    return tables


def write_outputs(
    tables: Sequence[Table],
    out: Path,
    command: str = "",
    axis: str = "",
    runs: Sequence[str] = (),
) -> list[Path]:
    """``<out>.md`` (the command and the ``runs`` it read, ``<recipe>/<hash>``, above the
    tables), ``<out>.csv`` and ``<out>.png``; returns the paths."""
    out.parent.mkdir(parents=True, exist_ok=True)
    md = out.with_suffix(".md")
    parts = [f"Made by `{command}`\n" if command else ""]
    if runs:
        parts.append("Runs read: " + ", ".join(f"`{r}`" for r in dict.fromkeys(runs)) + "\n")
    parts += [t.markdown() + "\n" for t in tables]
    md.write_text("\n".join(p for p in parts if p))
    csv_path = out.with_suffix(".csv")
    with csv_path.open("w", newline="") as f:
        writer = csv.writer(f)
        header = ["split", "row", "baseline", "metric", "mean", "std", "n", "low", "high"]
        writer.writerow(header)
        for t in tables:
            for row in t.rows:
                for m in t.metrics:
                    mean, std = t.cell(row, m)
                    low, high = t.interval(row, m) or ("", "")
                    writer.writerow(
                        [
                            t.split, row.label, row.baseline, m, mean,
                            "" if std is None else std, t.n(row, m), low, high,
                        ]
                    )  # fmt: skip
    png = _plot(tables, out.with_suffix(".png"), axis)
    return [md, csv_path, png]


def _plot(tables: Sequence[Table], path: Path, axis: str) -> Path:
    from zoo.viz.figures import new_figure, save_figure

    table = tables[0]
    metrics = table.metrics
    cols = min(4, len(metrics))
    rows_n = math.ceil(len(metrics) / cols)
    fig = new_figure(3.6 * cols, 2.9 * rows_n + (0.3 * len(table.rows) if not axis else 0))
    for i, metric in enumerate(metrics):
        ax = fig.add_subplot(rows_n, cols, i + 1)
        arrow = {True: " ↑", False: " ↓"}.get(table.directions.get(metric), "")
        if axis:
            series: dict[str, list[tuple[float, float, float]]] = {}
            for row in table.rows:
                if row.axis is None:
                    continue
                mean, std = table.cell(row, metric)
                series.setdefault(row.series, []).append((row.axis, mean, std or 0.0))
            for name, pts in series.items():
                pts.sort()
                xs, ys, es = zip(*pts, strict=True)
                ax.errorbar(xs, ys, yerr=es, marker="o", ms=3, label=name, capsize=2)
            if (
                series
                and max(r.axis or 1 for r in table.rows)
                / max(1e-9, min(r.axis or 1 for r in table.rows))
                > 10
            ):
                ax.set_xscale("log")
            ax.set_xlabel(axis)
            if i == 0:
                ax.legend(fontsize=7)
        else:
            labels = [r.label for r in table.rows]
            means = [table.cell(r, metric)[0] for r in table.rows]
            stds = [table.cell(r, metric)[1] or 0.0 for r in table.rows]
            colours = ["tab:gray" if r.baseline else "tab:blue" for r in table.rows]
            ax.barh(range(len(labels)), means, xerr=stds, color=colours)
            ax.set_yticks(range(len(labels)))
            ax.set_yticklabels(labels if i % cols == 0 else [""] * len(labels), fontsize=7)
            ax.invert_yaxis()
        ax.set_title(f"{table.split}: {metric}{arrow}", fontsize=9)
    return save_figure(fig, path, dpi=100)


def compare(
    sources: Sequence[str | Path],
    out: Path,
    group: str | None = None,
    splits: Sequence[str] | None = None,
    command: str = "",
    metrics: Sequence[str] | None = None,
) -> tuple[list[Table], list[Path]]:
    """Collect, tabulate and write: the whole of ``zoo compare`` (``metrics``: fnmatch patterns
    of the columns to keep)."""
    results, axis = collect(sources, group)
    rows, directions = build_rows(results)
    tables = make_tables(rows, directions, splits, metrics)
    runs = [r.run_id for r in results]
    return tables, write_outputs(tables, out, command, axis, runs)
