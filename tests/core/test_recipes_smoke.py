"""Every recipe in recipes/ composes and runs at a tiny size; and the contract of every
registered task: the first recipe of each task (the shipped recipes before the paper-size ones)
is also evaluated by ``zoo eval`` (the fit's metrics again), sampled by ``zoo sample`` where its
task has a sampler, and tabled by ``zoo compare``. A plugin's system has the same contract
(tests/core/test_plugin_system.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import REPO, TINY, tiny, zoo_in_process

from zoo.recipe import load_recipe
from zoo.registry import SAMPLERS, TASKS
from zoo.runs import fit

RECIPES = sorted(
    p.relative_to(REPO) for p in (REPO / "recipes").rglob("*.yaml") if "sweeps" not in p.parts
)


def contract_recipes() -> dict[str, Path]:
    """The recipe that carries each task's contract: the first of its shipped recipes, the
    paper-size ones after the others."""
    first: dict[str, Path] = {}
    for path in sorted(RECIPES, key=lambda p: ("paper" in p.parts, str(p))):
        first.setdefault(load_recipe(path).task_name, path)
    return first


CONTRACT = contract_recipes()


def test_every_registered_task_has_a_recipe_that_carries_its_contract():
    assert set(TASKS.names()) <= set(CONTRACT), set(TASKS.names()) - set(CONTRACT)


def check_contract(result, name: str, tmp_path: Path) -> None:
    """``zoo eval`` of the fit's best checkpoint gives its metrics, ``zoo sample`` (where the
    task has a sampler) writes files, ``zoo compare`` of the run writes its table."""
    checkpoint = str(result.run.best_checkpoint)
    out = tmp_path / "eval.json"
    done = zoo_in_process("eval", checkpoint, "--json", str(out))
    assert done.returncode == 0, done.stderr
    fitted = json.loads((result.run.path / "metrics.json").read_text())["metrics"]
    assert json.loads(out.read_text())["metrics"] == fitted
    if name in SAMPLERS:
        import trimesh

        box = tmp_path / "box.obj"
        trimesh.creation.box(extents=(0.3, 0.2, 0.4)).export(box)
        args = [a.format(box_mesh=box) for a in SAMPLERS.get(name).tiny_arguments]
        done = zoo_in_process("sample", checkpoint, *args, "--out", str(tmp_path / "samples"))
        assert done.returncode == 0, done.stderr
        assert any((tmp_path / "samples").iterdir()), done.stdout
    done = zoo_in_process("compare", str(result.run.path), "--out", str(tmp_path / "table"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "table.md").read_text().strip()


def test_there_are_recipes():
    assert Path("recipes/vae_occupancy.yaml") in RECIPES


@pytest.fixture(scope="module")
def shared_home(tmp_path_factory) -> Path:
    """One ZOO_HOME for the recipes: the tiny VAE most of them require is fitted once."""
    return tmp_path_factory.mktemp("smoke-home")


#: variants whose components a fast recipe already runs (the cascade's stages, its encoders):
#: in the slow suite (issue 37, the fast suite's budget)
SLOW_RECIPES = {
    Path("recipes/world_model_cascade_pretrained.yaml"),
    Path("recipes/world_model_cascade_resnet.yaml"),
    Path("recipes/paper/world_model_cascade.yaml"),
}


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=pytest.mark.slow) if p in SLOW_RECIPES else p for p in RECIPES],
    ids=str,
)
def test_recipe_runs_at_tiny_size(path, shared_home, monkeypatch, tmp_path):
    # every component the recipes name (each encoding, denoiser, objective and conditioner of
    # the tactile-exploration paper's tables) trains a few steps and is evaluated
    monkeypatch.setenv("ZOO_HOME", str(shared_home))
    overrides = tiny(path, pictures=False)
    if load_recipe(path).cfg["data"]["name"] == "lerobot":  # a dataset on disk: write one
        from lerobot_files import CAMERA, write_lerobot_dataset

        root = write_lerobot_dataset(tmp_path / "lerobot", "v3.0", [12, 13, 12, 14])
        overrides += [f"data.root={root}", f"data.camera={CAMERA}", "task.action_dim=4"]
    if load_recipe(path).cfg["data"]["name"] == "acronym":  # ACRONYM's files: write some
        from acronym_files import write_acronym_set

        files = write_acronym_set(tmp_path / "acronym")
        overrides += [f"data.files={files}/*.h5", f"data.mesh_root={tmp_path / 'acronym'}"]
    recipe = load_recipe(path, overrides)
    result = fit(recipe)
    assert result.run.finished
    assert result.metrics["metrics"], "the run reported no metrics"
    if CONTRACT.get(recipe.task_name) == path:
        check_contract(result, recipe.task_name, tmp_path)


def test_wandb_logger_writes_an_offline_run_named_from_the_hash(zoo_home):
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*TINY, "logger=wandb"])
    result = fit(recipe)
    runs = list((result.run.path / "wandb").glob(f"offline-run-*-{recipe.hash}"))
    assert len(runs) == 1, list((result.run.path / "wandb").iterdir())
    assert list(runs[0].glob("*.wandb")), "the offline run holds no data"
