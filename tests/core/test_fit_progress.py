"""A long ``zoo fit`` says where it is: the plan before it starts (stages fitted and reused),
``stage i/n: name`` with the time left from the recorded times of earlier runs, the steps' own
estimate while a stage trains, and each stage's time at the end; ``zoo sweep`` says how many
points are done and left and the time left."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml
from conftest import TINY, tiny

from zoo import callbacks
from zoo.progress import FitPlan, PlannedStage, format_duration, recorded_time, sweep_time_left
from zoo.recipe import load_recipe
from zoo.runs import Refit, compose, fit, plan_fit
from zoo.sweep import load_sweep, run_sweep

WARM = "recipes/cond_fm_contacts_warm.yaml"  # requires the VAE
WARM_TINY = tiny(WARM, pictures=False)


def write_run(root: Path, name: str, run_hash: str, **parts: float) -> Path:
    folder = root / name / run_hash
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps({"wall_time_s": parts, "metrics": {}}))
    return folder


@pytest.mark.parametrize(
    ("seconds", "words"),
    [(0.4, "0 s"), (42, "42 s"), (185, "3 min 05 s"), (3725, "1 h 02 min")],
)
def test_durations_read_as_a_person_says_them(seconds, words):
    assert format_duration(seconds) == words


def test_a_recorded_time_is_the_newest_finished_run_of_the_recipe(tmp_path):
    write_run(tmp_path, "vae", "aaa", prepare=10, fit=100, test=20)
    newest = write_run(tmp_path, "vae", "bbb", prepare=0, fit=90, test=30)
    (tmp_path / "vae" / "ccc").mkdir()  # unfinished: no metrics.json
    found = recorded_time("vae", "zzz", tmp_path)  # no run of this hash: the newest of any
    assert found.source == newest / "metrics.json"
    assert found.total() == 120
    own = recorded_time("vae", "aaa", tmp_path)  # its own hash first
    assert own.total() == 130 and own.total(with_prepare=False) == 120
    assert recorded_time("flow", "aaa", tmp_path) is None


def test_the_estimate_from_recorded_times_is_their_sum():
    recorded = [
        PlannedStage("requires.vae", "vae", "h1", True, recorded=_time(30, 400, 60)),
        PlannedStage("requires.warm", "warm", "h2", True, recorded=_time(5, 150, 170),
                     prepares=False),
        PlannedStage("", "model", "h3", True, recorded=_time(5, 170, 250), prepares=False),
    ]  # fmt: skip
    lines: list[str] = []
    plan = FitPlan(recorded, lines.append)
    total, unknown = plan.time_left()
    assert total == (30 + 400 + 60) + (150 + 170) + (170 + 250) and unknown == []
    assert plan.time_left(2) == (420, [])
    label = plan.started("h2")
    assert label == "stage 2/3: warm"
    assert lines[-1] == f"stage 2/3: warm (h2); time left: about {format_duration(740)} " \
        "(recorded times of earlier runs)"  # fmt: skip


def test_a_stage_without_recorded_time_is_named_unknown():
    stages = [
        PlannedStage("requires.vae", "vae", "h1", False, reused_from="/runs/vae/h1"),
        PlannedStage("", "model", "h3", True),
    ]
    lines: list[str] = []
    FitPlan(stages, lines.append).announce()
    assert lines[0] == "plan: 1 stage(s) to fit, 1 reused"
    assert lines[1] == "  reuse  requires.vae: vae (h1) from /runs/vae/h1"
    assert lines[2] == "  fit    model (h3), no earlier run"
    assert "unknown for model" in lines[3]


def test_a_sweeps_time_left_takes_recorded_times_then_the_mean_so_far():
    assert sweep_time_left([10.0, None, 30.0], []) == (40.0, 1)
    assert sweep_time_left([10.0, None, 30.0], [20.0, 40.0]) == (70.0, 0)


def _time(prepare: float, fit: float, test: float):
    from zoo.progress import RecordedTime

    return RecordedTime({"prepare": prepare, "fit": fit, "test": test}, Path("metrics.json"))


def test_a_multi_stage_fit_plans_numbers_its_stages_and_times_them(zoo_home, monkeypatch):
    monkeypatch.setattr(callbacks, "PROGRESS_EVERY_S", 0.0)  # a clock line at every step
    recipe = load_recipe(WARM, WARM_TINY)
    first: list[str] = []
    fit(recipe, echo=first.append)
    assert first[0] == "plan: 2 stage(s) to fit, 0 reused"
    assert first[1].startswith("  fit    requires.vae: vae_occupancy (")
    assert any(m.startswith("stage 1/2: vae_occupancy (") for m in first)
    steps = [m for m in first if m.startswith("stage 2/2: cond_fm_contacts_warm: step ")]
    assert steps and re.search(r"step \d+/\d+ after \d+ s, about \d+ s of training left", steps[0])
    assert any(m.startswith("stage 2/2: cond_fm_contacts_warm: evaluation batch") for m in first)
    assert first[-4] == "stage times:"
    assert first[-3].startswith("  requires.vae: vae_occupancy: ")
    assert first[-1].startswith("  total ")

    # fitted again: the estimate is the sum of the first run's recorded times
    runs = zoo_home / "runs"
    walls = [
        json.loads(next((runs / name).glob("*/metrics.json")).read_text())["wall_time_s"]
        for name in ("vae_occupancy", "cond_fm_contacts_warm")
    ]
    plan = plan_fit(recipe, compose(recipe), Refit.of(True))
    # the data is prepared now: no stage prepares it again
    expected = sum(w["fit"] + w["test"] for w in walls)
    assert plan.time_left() == (pytest.approx(expected), [])
    again: list[str] = []
    fit(recipe, refit=True, echo=again.append)
    (start,) = [m for m in again if m.startswith("stage 1/2: vae_occupancy (")]
    assert start.endswith(f"about {format_duration(expected)} (recorded times of earlier runs)")

    # everything finished: no plan, one line
    last: list[str] = []
    fit(recipe, echo=last.append)
    assert last == [f"cond_fm_contacts_warm: already finished in {again_run(zoo_home)} "
                    "(use --fresh to train again)"]  # fmt: skip


def again_run(home: Path) -> Path:
    (run,) = (home / "runs" / "cond_fm_contacts_warm").iterdir()
    return run


def test_a_sweep_says_points_done_and_left(zoo_home, tmp_path):
    sweep_file = tmp_path / "s.yaml"
    base = Path("recipes/vae_occupancy.yaml").resolve()
    overrides = {
        k: yaml.safe_load(v) for k, v in (o.split("=", 1) for o in [*TINY, "task.pictures=0"])
    }
    sweep_file.write_text(
        f"recipe: {base}\nset: {json.dumps(overrides)}\npoints: [{{label: vae}}]\nseeds: [0, 1]\n"
    )  # fmt: skip
    lines: list[str] = []
    sweep = run_sweep(load_sweep(sweep_file), echo=lines.append)
    heads = [m for m in lines if m.startswith("sweep s [")]
    assert "0 done, 2 left" in heads[0] and "time left unknown until a point finishes" in heads[0]
    # the second point's recipe ran before (the first point): its recorded time
    first = Path(sweep.points[0].run) / "metrics.json"
    took = sum(json.loads(first.read_text())["wall_time_s"].values())
    assert heads[1].endswith(f"1 done, 1 left, about {format_duration(took)} left (recorded times)")
