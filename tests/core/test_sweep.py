"""`zoo sweep`: points from a grid, skipped by hash, failures recorded, resumable."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import REPO, TINY, zoo_in_process

from zoo.errors import RecipeError
from zoo.recipe import load_recipe
from zoo.sweep import describe, load_sweep, run_sweep

VAE = Path("recipes/vae_occupancy.yaml").resolve()


def tiny_set() -> str:
    """TINY as the YAML of a sweep's `set:` mapping."""
    items = []
    for item in TINY:
        key, _, value = item.partition("=")
        items.append(f"  {key}: {value}")
    return "\n".join(items)


def write_sweep(folder: Path, body: str, name: str = "vae_sweep") -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(f"recipe: {VAE}\nset:\n{tiny_set()}\n  task.vae.hidden: 8\n{body}")
    return path


def test_points_are_the_product_of_rows_grid_and_seeds(tmp_path):
    sweep = load_sweep(
        write_sweep(
            tmp_path,
            "points:\n"
            "  - {label: 'no encoding', set: {task.vae.encoding: {name: none}}}\n"
            "  - {label: fourier, set: {task.vae.encoding: {name: fourier, n_features: 8}}}\n"
            "grid: {task.vae.latent_dim: [8, 16]}\nseeds: [0, 1]\n",
        )
    )
    assert len(sweep.points) == 8
    assert sweep.points[0].label == "no encoding, task.vae.latent_dim=8"
    # each point is the base recipe with its overrides: the same hash as `zoo fit` would give
    first = sweep.points[0]
    assert first.hash == load_recipe(VAE, first.overrides).hash
    assert sweep.recipes[4].cfg["task"]["vae"]["encoding"]["name"] == "fourier"
    assert sweep.recipes[3].cfg["seed"] == 1
    assert len({p.hash for p in sweep.points}) == 8


SHIPPED = sorted(p.relative_to(REPO) for p in (REPO / "recipes" / "sweeps").rglob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED, ids=str)
def test_every_shipped_sweep_loads_and_names_its_commands(path, monkeypatch):
    """A setting renamed under a sweep fails here, not hours into a run; and its header holds
    the two commands that run it and write its table (the traceability of docs/results)."""
    monkeypatch.chdir(REPO)
    sweep = load_sweep(path)
    assert sweep.points and all(p.hash for p in sweep.points)
    header = path.read_text()
    assert f"zoo sweep {path.as_posix()}" in header
    assert f"zoo compare {path.as_posix()}" in header


def test_a_point_of_its_own_seeds_repeats_alone(tmp_path):
    """A table's headline row over seeds, the other rows once: the row's spread for scale."""
    sweep = load_sweep(
        write_sweep(
            tmp_path,
            "points:\n"
            "  - {label: default, seeds: [0, 1, 2]}\n"
            "  - {label: 'latent 8', set: {task.vae.latent_dim: 8}}\n",
        )
    )
    assert [(p.label, p.seed) for p in sweep.points] == [
        ("default", 0), ("default", 1), ("default", 2), ("latent 8", None),
    ]  # fmt: skip
    assert [r.cfg["seed"] for r in sweep.recipes[:3]] == [0, 1, 2]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            "points:\n  - {label: a, set: {task.vae.latnt_dim: 8}}\n",
            "did you mean 'task.vae.latent_dim'",
        ),
        ("grid: {}\n", "grid: is empty"),
        ("grid: {task.lr: []}\n", "grid: is empty"),
        ("points: []\n", "points: is empty"),
        ("", "has no points"),
        ("grid: {task.lr: [0.1]}\nrows: 3\n", "unknown sweep key 'rows'"),
        ("grid: {task.lr: [0.1]}\nevaluate: {nothing: [1]}\n", "evaluate.nothing"),
        ("grid: {task.lr: [0.1]}\nevaluate_splits: [vall]\n", "evaluate_splits: must list"),
    ],
)
def test_bad_sweeps_fail_before_anything_runs(tmp_path, zoo_home, body, message):
    with pytest.raises(RecipeError, match=message):
        load_sweep(write_sweep(tmp_path, body))
    assert not (zoo_home / "runs").exists()


def test_bad_sweep_is_a_one_line_error_on_the_command_line(tmp_path, zoo_home):
    path = write_sweep(tmp_path, "grid: {task.vae.hiden: [8]}\n")
    done = zoo_in_process("sweep", str(path))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "did you mean 'task.vae.hidden'" in done.stderr


def test_sweep_runs_records_failures_and_resumes(tmp_path, zoo_home):
    path = write_sweep(
        tmp_path,
        "points:\n"
        "  - {label: 'no encoding', set: {task.vae.encoding: {name: none}}}\n"
        "  - {label: 'bad lr', set: {task.lr: -1.0}}\n"
        "  - {label: learnable, set: {task.vae.encoding: {name: learnable, n_freqs: 2}}}\n"
        "evaluate: {pictures: [false]}\n",
    )
    messages: list[str] = []
    sweep = run_sweep(load_sweep(path), echo=messages.append)
    assert [p.status for p in sweep.points] == ["finished", "failed", "finished"]
    assert "Invalid learning rate" in sweep.points[1].error
    state = json.loads(sweep.state_file.read_text())
    assert [p["status"] for p in state["points"]] == ["finished", "failed", "finished"]
    evaluation = Path(state["points"][0]["evaluations"][0]["file"])
    assert json.loads(evaluation.read_text())["settings"] == {"pictures": False}
    run = Path(state["points"][0]["run"])
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["group"] == "vae_sweep" and metrics["hash"] == sweep.points[0].hash

    # a dry run reads the run folders: two finished, the failed one pending again
    listing = describe(load_sweep(path)).splitlines()
    assert [line.split()[0] for line in listing[:3]] == ["finished", "pending", "finished"]
    assert listing[3].startswith("2 of 3 finished, ")

    # started again: finished points are skipped by hash, the failed one is tried again
    messages.clear()
    again = run_sweep(load_sweep(path), echo=messages.append)
    assert sum("finished before" in m for m in messages) == 2
    assert sum("fitting" in m for m in messages) == 1
    assert json.loads((run / "metrics.json").read_text()) == metrics
    assert [p.status for p in again.points] == ["finished", "failed", "finished"]


def test_a_sweep_that_chooses_evaluates_every_point_on_val(tmp_path, zoo_home):
    """``evaluate_splits`` alone: each point's checkpoint evaluated once more, on val and
    ood_val, and ``zoo compare`` of the sweep shows those splits only."""
    from zoo.compare import compare

    path = write_sweep(tmp_path, "grid: {task.lr: [1.0e-3]}\nevaluate_splits: [val, ood_val]\n")
    sweep = run_sweep(load_sweep(path), echo=lambda _: None)
    (evaluation,) = sweep.points[0].evaluations
    assert evaluation.status == "finished" and evaluation.splits == ["val", "ood_val"]
    metrics = json.loads(Path(evaluation.file).read_text())["metrics"]
    assert {key.split("/")[0] for key in metrics} == {"val", "ood_val"}
    fitted = json.loads((Path(sweep.points[0].run) / "metrics.json").read_text())["metrics"]
    assert {key.split("/")[0] for key in fitted} == {"test", "ood_test"}
    tables, _ = compare([str(path)], tmp_path / "table")
    assert [t.split for t in tables] == ["val", "ood_val"]


def test_a_machines_share_of_points_and_the_wandb_agent_config(tmp_path, zoo_home):
    import yaml

    from zoo.cli import main

    path = write_sweep(tmp_path, "grid: {seed: [0, 1, 2]}\n")
    out = tmp_path / "agent.yaml"
    assert main(["sweep", str(path), "--wandb-config", str(out)]) == 0
    config = yaml.safe_load(out.read_text())
    assert config["parameters"] == {"point": {"values": [0, 1, 2]}}
    assert config["command"] == ["zoo", "sweep", str(path), "${args}"]
    # what an agent runs: `zoo sweep FILE --point=1`
    assert main(["sweep", str(path), "--point=1"]) == 0
    state = json.loads((zoo_home / "sweeps" / "vae_sweep" / "state.json").read_text())
    assert [p["status"] for p in state["points"]] == ["pending", "finished", "pending"]
    with pytest.raises(RecipeError, match="there is no point 3"):
        run_sweep(load_sweep(path), only=[3])
