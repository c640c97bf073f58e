"""`zoo compare`: tables from run folders and sweeps, checked on hand-made runs."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from conftest import zoo_in_process

from zoo.compare import compare
from zoo.errors import UsageError


def fake_run(
    root: Path, name: str, latent_dim: int, seed: int, metrics: dict, group: str = "g"
) -> Path:
    """A finished run folder as `zoo fit` writes it, with chosen metrics."""
    folder = root / "runs" / name / f"{name}{latent_dim}s{seed}"
    folder.mkdir(parents=True)
    (folder / "recipe.yaml").write_text(
        f"name: {name}\nseed: {seed}\ndata: {{name: grasps}}\n"
        f"task: {{name: latent_flow, vae: {{name: occupancy, latent_dim: {latent_dim}}}}}\n"
    )
    (folder / "metrics.json").write_text(
        json.dumps(
            {
                "recipe": name,
                "row": "flow_gaussian",
                "group": group,
                "higher_is_better": {"iou": True, "chamfer": False},
                "metrics": metrics,
            }
        )
    )
    return folder


def flow_metrics(iou: float, chamfer: float) -> dict:
    return {
        "val/flow_gaussian/iou": iou,
        "val/flow_gaussian/chamfer": chamfer,
        "val/nearest_shape/iou": 0.5,
        "val/nearest_shape/chamfer": 0.05,
    }


def test_table_averages_seeds_bolds_the_best_and_lists_baselines_once(tmp_path, zoo_home):
    runs = [
        fake_run(zoo_home, "fm", 32, 0, flow_metrics(0.30, 0.08)),
        fake_run(zoo_home, "fm", 32, 1, flow_metrics(0.40, 0.06)),
        fake_run(zoo_home, "fm", 64, 0, flow_metrics(0.20, 0.05)),
    ]
    tables, paths = compare(runs, tmp_path / "table", command="zoo compare ...")
    (table,) = tables
    assert table.metrics == ["iou", "chamfer"]
    labels = [r.label for r in table.rows]
    assert labels == [
        "task.vae.latent_dim=32",
        "task.vae.latent_dim=64",
        "baseline: nearest_shape",
    ]
    md = paths[0].read_text()
    assert "| val | iou ↑ | chamfer ↓ |" in md
    std = math.sqrt(((0.30 - 0.35) ** 2 + (0.40 - 0.35) ** 2) / 1)
    assert f"**0.3500 ± {std:.4f} (n=2)**" in md  # best IoU: the 32-d pair of seeds
    assert "| task.vae.latent_dim=64 | 0.2000 (n=1) | **0.0500 (n=1)** |" in md
    # baselines pool the seeds of the first label that has them, and are never bold
    assert "| baseline: nearest_shape | 0.5000 ± 0.0000 (n=2) | 0.0500 ± 0.0000 (n=2) |" in md
    assert "Runs read: `fm/fm32s0`, `fm/fm32s1`, `fm/fm64s0`" in md
    with paths[1].open() as f:
        rows = list(csv.DictReader(f))
    first = next(r for r in rows if r["row"] == "task.vae.latent_dim=32" and r["metric"] == "iou")
    assert float(first["mean"]) == pytest.approx(0.35) and first["n"] == "2"
    assert paths[2].stat().st_size > 0 and paths[2].suffix == ".png"


def test_group_finds_the_runs_of_a_wandb_group(tmp_path, zoo_home):
    fake_run(zoo_home, "fm", 32, 0, flow_metrics(0.3, 0.1), group="mine")
    fake_run(zoo_home, "fm", 64, 0, flow_metrics(0.2, 0.1), group="other")
    tables, _ = compare([], tmp_path / "t", group="mine")
    assert [r.label for r in tables[0].rows if not r.baseline] == ["fm"]
    with pytest.raises(UsageError, match="wandb group 'none'"):
        compare([], tmp_path / "t", group="none")


def test_runs_without_common_metrics_are_a_one_line_error(tmp_path, zoo_home):
    a = fake_run(zoo_home, "fm", 32, 0, {"val/flow_gaussian/iou": 0.3})
    b = fake_run(zoo_home, "fm", 64, 0, {"val/flow_gaussian/chamfer": 0.1})
    done = zoo_in_process("compare", str(a), str(b), "--out", str(tmp_path / "t"))
    assert done.returncode == 2
    assert "no metric in common" in done.stderr and done.stderr.count("\n") == 1
    assert not (tmp_path / "t.md").exists()


def test_a_folder_that_is_no_run_is_refused(tmp_path, zoo_home):
    with pytest.raises(UsageError, match="not a run folder nor a sweep"):
        compare([tmp_path], tmp_path / "t")


def test_metric_patterns_keep_only_the_matching_columns(tmp_path, zoo_home):
    runs = [fake_run(zoo_home, "fm", d, 0, flow_metrics(0.3, 0.08)) for d in (32, 64)]
    (table,) = compare(runs, tmp_path / "t", metrics=["ch*"])[0]
    assert table.metrics == ["chamfer"]
    with pytest.raises(
        UsageError, match="--metric fid matches none of val's metrics: iou, chamfer"
    ):
        compare(runs, tmp_path / "t", metrics=["fid"])


def test_paired_differences_get_a_table_of_their_own_and_no_empty_rows(tmp_path, zoo_home):
    metrics = {
        **flow_metrics(0.55, 0.04),
        "val_difference/model_vs_nearest_shape/iou": 0.05,
        "val_difference/model_vs_nearest_shape/iou_low": 0.01,
        "val_difference/model_vs_nearest_shape/iou_high": 0.09,
    }
    run = fake_run(zoo_home, "fm", 32, 0, metrics)
    tables, paths = compare([run], tmp_path / "table", command="zoo compare ...")
    assert [t.split for t in tables] == ["val", "val_difference"]
    val, difference = tables
    assert "difference: model_vs_nearest_shape" not in [r.label for r in val.rows]
    assert [r.label for r in difference.rows] == ["difference: model_vs_nearest_shape"]
    assert difference.metrics == ["iou"]  # the bounds are in the mean's cell
    row = "| difference: model_vs_nearest_shape | 0.0500 [0.0100, 0.0900] (n=1) |"
    assert row in paths[0].read_text()


def test_a_models_refined_samples_stay_with_their_model(tmp_path, zoo_home):
    """A row made from the model's own outputs (its refined samples: ``variant_rows``) is each
    model's own, as a sweep's evaluations at two temperatures need; a baseline is listed once."""

    def with_refined(iou: float) -> dict:
        return {**flow_metrics(iou, 0.04), "val/flow_gaussian_refined/iou": iou + 0.01,
                "val/flow_gaussian_refined/chamfer": 0.03}  # fmt: skip

    runs = [fake_run(zoo_home, "fm", d, 0, with_refined(iou)) for d, iou in ((32, 0.5), (64, 0.6))]
    (table,) = compare(runs, tmp_path / "t")[0]
    labels = [r.label for r in table.rows]
    assert labels[2:4] == [
        "flow_gaussian_refined, task.vae.latent_dim=32",
        "flow_gaussian_refined, task.vae.latent_dim=64",
    ]
    assert table.cell(table.rows[3], "iou")[0] == pytest.approx(0.61)
    assert "baseline: flow_gaussian_refined" not in labels
    # a run that says it has no variants: the row is a baseline, listed once
    for run in runs:
        info = json.loads((run / "metrics.json").read_text())
        (run / "metrics.json").write_text(json.dumps({**info, "variant_rows": []}))
    (table,) = compare(runs, tmp_path / "t")[0]
    assert [r.label for r in table.rows].count("baseline: flow_gaussian_refined") == 1


def difference_metrics(d: float, low: float, high: float) -> dict:
    return {
        **flow_metrics(0.5 + d, 0.04),
        "val_difference/model_vs_nearest_shape/iou": d,
        "val_difference/model_vs_nearest_shape/iou_low": low,
        "val_difference/model_vs_nearest_shape/iou_high": high,
    }


def test_paired_differences_pool_the_seeds_bootstrap_intervals(tmp_path, zoo_home):
    # two seeds whose paired bootstrap intervals have half-widths 0.04 and 0.02
    runs = [
        fake_run(zoo_home, "fm", 32, 0, difference_metrics(0.05, 0.01, 0.09)),
        fake_run(zoo_home, "fm", 32, 1, difference_metrics(0.03, 0.01, 0.05)),
        fake_run(zoo_home, "fm", 64, 0, difference_metrics(0.50, 0.40, 0.60)),  # another label
    ]
    tables, paths = compare(runs, tmp_path / "t")
    difference = tables[1]
    # each label's differences are its own, named after it
    row, other = difference.rows
    assert row.label == "difference: model_vs_nearest_shape, task.vae.latent_dim=32"
    assert difference.cell(other, "iou")[0] == pytest.approx(0.50)
    mean, std = difference.cell(row, "iou")
    assert mean == pytest.approx(0.04) and std == pytest.approx(math.sqrt(2 * 0.01**2))
    # the mean of two seeds' means: its standard error is sqrt(se0^2 + se1^2) / 2
    se = math.sqrt((0.04 / 1.959964) ** 2 + (0.02 / 1.959964) ** 2) / 2
    low, high = difference.interval(row, "iou")
    assert low == pytest.approx(0.04 - 1.959964 * se) and high == pytest.approx(
        0.04 + 1.959964 * se
    )
    with paths[1].open() as f:
        pooled = next(r for r in csv.DictReader(f) if r["split"] == "val_difference")  # 32's
    assert pooled["n"] == "2" and float(pooled["low"]) == pytest.approx(low)


def test_how_flat_each_models_training_ended_is_a_table_pooled_over_seeds(tmp_path, zoo_home):
    runs = [
        fake_run(zoo_home, "fm", 32, 0, flow_metrics(0.30, 0.08)),
        fake_run(zoo_home, "fm", 32, 1, flow_metrics(0.40, 0.06)),
        fake_run(zoo_home, "fm", 64, 0, flow_metrics(0.20, 0.05)),
    ]
    for folder, change in zip(runs, (0.004, 0.008, 0.03), strict=True):
        record = json.loads((folder / "metrics.json").read_text())
        record["validation_curve"] = {"monitor": "val/iou", "late_change": change}
        (folder / "metrics.json").write_text(json.dumps(record))
    tables, paths = compare(runs, tmp_path / "table", command="zoo compare ...")
    curve = next(t for t in tables if t.split == "val_curve")
    assert curve.metrics == ["late_change val/iou"]
    md = paths[0].read_text()
    std = math.sqrt((0.004 - 0.006) ** 2 + (0.008 - 0.006) ** 2)
    assert "| val_curve | late_change val/iou ↓ |" in md
    assert f"| task.vae.latent_dim=32 | **0.0060 ± {std:.4f} (n=2)** |" in md
    assert "| task.vae.latent_dim=64 | 0.0300 (n=1) |" in md
    # --metric picks the evaluation columns; the curve's table stays whole beside them
    tables, _ = compare(runs, tmp_path / "iou", command="zoo compare ...", metrics=["iou"])
    assert [t.split for t in tables if t.split == "val_curve"] == ["val_curve"]
    assert all(t.metrics == ["iou"] for t in tables if t.split == "val")
    # runs recorded before `late_trend` existed get both measures from their validation.csv:
    # steps 60, 80, 100; the range from step 80 on, the mean after 80 minus the one up to it
    values = [(0.5, 0.5, 0.5), (0.5, 0.6, 0.5), (0.5, 0.52, 0.56)]
    for folder, (a, b, c) in zip(runs, values, strict=True):
        (folder / "validation.csv").write_text(f"step,val/iou\n60,{a}\n80,{b}\n100,{c}\n")
    tables, paths = compare(runs, tmp_path / "trend", command="zoo compare ...")
    curve = next(t for t in tables if t.split == "val_curve")
    assert curve.metrics == ["late_change val/iou", "late_trend val/iou"]
    md = paths[0].read_text()
    sd = math.sqrt(0.005)  # of 0.0 and 0.1 (the range), and of 0.0 and -0.1 (the trend)
    assert f"| task.vae.latent_dim=32 | 0.0500 ± {sd:.4f} (n=2) | -0.0500 ± {sd:.4f} (n=2) |" in md
    assert "| task.vae.latent_dim=64 | **0.0400 (n=1)** | 0.0400 (n=1) |" in md
    # a run from before validation curves has none: no table for it
    (folder,) = [fake_run(zoo_home, "fm", 16, 0, flow_metrics(0.1, 0.1))]
    tables, _ = compare([folder], tmp_path / "old", command="zoo compare ...")
    assert [t.split for t in tables] == ["val"]
