"""Checkpoints written before the systems moved into ``zoo/systems/`` still load, evaluate and
sample: a user's trained models outlive a reorganisation of zoo's modules.

The run folders under ``tests/fixtures/runs/`` hold each system's main task at tiny size and the
stages it requires, written by ``python tests/fixtures/tiny_runs.py checkpoints`` at the commit
before the move (their checkpoints without optimiser states).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from conftest import REPO, assert_same_metrics, zoo_in_process

RUNS = REPO / "tests" / "fixtures" / "runs"
#: each system's main task and the recipe whose run holds it, by the system's name
TASKS = {
    "shape_from_grasp": ("latent_flow", "cond_fm_contacts"),
    "voxel_ldm": ("voxel_ldm", "voxel_ldm_class"),
    "pregrasp": ("grasp_net", "grasp_net"),
    "vision_to_touch": ("gasf_gan", "vision_to_touch"),
    "world_model": ("world_model", "world_model_cascade_stage2"),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """A copy of the committed runs: an evaluation writes pictures beside its run folder."""
    copy = tmp_path_factory.mktemp("committed") / "runs"
    shutil.copytree(RUNS, copy)
    return copy


def checkpoint(runs: Path, system: str) -> str:
    (path,) = (runs / TASKS[system][1]).glob("*/checkpoints/best.ckpt")
    return str(path)


def sample_arguments(system: str, tmp_path: Path) -> list[str]:
    """What ``zoo sample`` needs of each system beside the checkpoint, at tiny size."""
    if system == "shape_from_grasp":
        return ["--val-index", "0", "--samples", "2", "--resolution", "16"]
    if system == "voxel_ldm":
        return ["--samples", "2", "--steps", "2"]
    if system == "pregrasp":
        import trimesh

        mesh = tmp_path / "box.obj"
        trimesh.creation.box(extents=(0.3, 0.2, 0.4)).export(mesh)
        return ["--mesh", str(mesh), "--top-k", "2"]
    if system == "vision_to_touch":
        return ["--val-index", "0"]
    return ["--val-index", "0", "--horizon", "2"]


@pytest.mark.parametrize("system", sorted(TASKS))
def test_a_committed_checkpoint_loads_as_its_task(system, runs):
    import zoo
    from zoo.recipe import Recipe

    task = zoo.load(checkpoint(runs, system))
    assert Recipe.from_yaml(task.recipe_yaml).task_name == TASKS[system][0]
    assert not task.training


@pytest.mark.parametrize("system", sorted(TASKS))
def test_a_committed_checkpoint_samples(system, runs, tmp_path):
    out = tmp_path / "samples"
    args = sample_arguments(system, tmp_path)
    done = zoo_in_process("sample", checkpoint(runs, system), *args, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert [p for p in out.rglob("*") if p.is_file()], f"zoo sample wrote nothing: {done.stdout}"


@pytest.mark.parametrize("system", sorted(TASKS))
def test_a_committed_checkpoint_evaluates(system, runs, tmp_path):
    out = tmp_path / "metrics.json"
    done = zoo_in_process("eval", checkpoint(runs, system), "--json", str(out))
    assert done.returncode == 0, done.stderr
    metrics = json.loads(out.read_text())["metrics"]
    fitted = json.loads((Path(checkpoint(runs, system)).parents[1] / "metrics.json").read_text())
    fitted = fitted["metrics"]
    assert_same_metrics(metrics, fitted, system)
