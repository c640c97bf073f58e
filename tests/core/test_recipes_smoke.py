"""Every recipe in recipes/ composes and runs at a tiny size."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import REPO, TINY, tiny

from zoo.recipe import load_recipe
from zoo.runs import fit

RECIPES = sorted(
    p.relative_to(REPO) for p in (REPO / "recipes").rglob("*.yaml") if "sweeps" not in p.parts
)


def test_there_are_recipes():
    assert Path("recipes/vae_occupancy.yaml") in RECIPES


@pytest.fixture(scope="module")
def shared_home(tmp_path_factory) -> Path:
    """One ZOO_HOME for the recipes: the tiny VAE most of them require is fitted once."""
    return tmp_path_factory.mktemp("smoke-home")


@pytest.mark.parametrize("path", RECIPES, ids=str)
def test_recipe_runs_at_tiny_size(path, shared_home, monkeypatch, tmp_path):
    # every component the recipes name (each encoding, denoiser, objective and conditioner of
    # the tactile-exploration paper's tables) trains a few steps and is evaluated
    monkeypatch.setenv("ZOO_HOME", str(shared_home))
    overrides = tiny(path, pictures=False)
    if load_recipe(path).cfg["data"]["name"] == "lerobot":  # a dataset on disk: write one
        from lerobot_files import CAMERA, write_lerobot_dataset

        root = write_lerobot_dataset(tmp_path / "lerobot", "v3.0", [12, 13, 12, 14])
        overrides += [f"data.root={root}", f"data.camera={CAMERA}"]
    if load_recipe(path).cfg["data"]["name"] == "acronym":  # ACRONYM's files: write some
        from acronym_files import write_acronym_set

        files = write_acronym_set(tmp_path / "acronym")
        overrides += [f"data.files={files}/*.h5", f"data.mesh_root={tmp_path / 'acronym'}"]
    recipe = load_recipe(path, overrides)
    result = fit(recipe)
    assert result.run.finished
    assert result.metrics["metrics"], "the run reported no metrics"


def test_wandb_logger_writes_an_offline_run_named_from_the_hash(zoo_home):
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*TINY, "logger=wandb"])
    result = fit(recipe)
    runs = list((result.run.path / "wandb").glob(f"offline-run-*-{recipe.hash}"))
    assert len(runs) == 1, list((result.run.path / "wandb").iterdir())
    assert list(runs[0].glob("*.wandb")), "the offline run holds no data"
