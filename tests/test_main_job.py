"""The main job at tiny size: VAE, warm-init and Gaussian flow stages, evaluation and sampling."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
from conftest import ZOO, tiny

from zoo.recipe import load_recipe
from zoo.runs import fit

ROWS = ("flow_gaussian", "flow_warm", "vae_recon", "random_latent", "nearest_shape")
SHAPE_METRICS = ("iou", "chamfer", "extdf", "rayv")


@pytest.fixture(scope="module")
def main_run(tmp_path_factory, shared_cache):
    home = tmp_path_factory.mktemp("main-job")
    old = {k: os.environ.get(k) for k in ("ZOO_HOME", "ZOO_CACHE")}
    os.environ.update(ZOO_HOME=str(home), ZOO_CACHE=str(shared_cache))
    try:
        messages: list[str] = []
        result = fit(
            load_recipe("recipes/cond_fm_contacts.yaml", tiny("recipes/cond_fm_contacts.yaml")),
            echo=messages.append,
        )
    finally:
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return home, result, messages


def test_required_stages_run_once_and_share_the_vae(main_run):
    home, result, messages = main_run
    assert any("requires.vae: no finished vae_occupancy run" in m for m in messages)
    assert any("requires.warm: no finished cond_fm_contacts_warm run" in m for m in messages)
    assert any(
        "requires.vae: reusing vae_occupancy run" in m for m in messages
    )  # the warm stage's VAE
    assert len(list((home / "runs" / "vae_occupancy").iterdir())) == 1


def test_metrics_table_has_every_row_on_both_splits(main_run):
    _, result, _ = main_run
    saved = json.loads(result.run.metrics_file.read_text())["metrics"]
    for split in ("val", "heldout"):
        for row in ROWS:
            for metric in SHAPE_METRICS:
                value = saved[f"{split}/{row}/{metric}"]
                assert value is not None and value >= 0, (split, row, metric)


def test_pictures_are_written(main_run):
    _, result, _ = main_run
    pictures = list((result.run.path / "pictures").glob("val_*.png"))
    assert pictures and all(p.stat().st_size > 10_000 for p in pictures)


def sample(home: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [ZOO, "sample", *args],
        capture_output=True,
        text=True,
        env={**os.environ, "ZOO_HOME": str(home)},
    )


def test_sample_from_a_val_grasp_writes_mesh_grid_and_picture(main_run, tmp_path):
    home, result, _ = main_run
    out = sample(
        home,
        str(result.run.best_checkpoint),
        "--val-index",
        "0",
        "--samples",
        "2",
        "--resolution",
        "16",
        "--out",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stderr
    import numpy as np

    grid = np.load(tmp_path / "val_0000.npz")
    assert grid["probability"].shape == (16, 16, 16) and grid["latents"].shape == (2, 32)
    assert grid["probability"].min() >= 0 and grid["probability"].max() <= 1
    assert (tmp_path / "val_0000.png").stat().st_size > 10_000


def test_sample_refuses_bad_grasps_and_other_checkpoints_writing_nothing(main_run, tmp_path):
    home, result, _ = main_run
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"contacts": [[0, 0, 2.0]], "normals": [[0, 0, 1]]}))
    out_dir = tmp_path / "out"
    out = sample(home, str(result.run.best_checkpoint), "--grasp", str(bad), "--out", str(out_dir))
    assert out.returncode == 2 and "outside the cube" in out.stderr and not out_dir.exists()
    vae_ckpt = next((home / "runs" / "vae_occupancy").glob("*/checkpoints/best.ckpt"))
    out = sample(home, str(vae_ckpt), "--val-index", "0", "--out", str(out_dir))
    assert out.returncode == 2 and "needs a flow checkpoint" in out.stderr and not out_dir.exists()
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_denoiser_size_in_the_recipe_must_agree_with_what_the_task_supplies(tmp_path):
    def show(*overrides: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [ZOO, "show", "recipes/cond_fm_contacts.yaml", *overrides],
            capture_output=True,
            text=True,
        )

    # the sizes a recipe wrote before the task supplied them still work where they agree
    assert show("task.denoiser.dim=32", "task.denoiser.cond_dim=128").returncode == 0
    out = show("task.denoiser.dim=7")
    assert out.returncode == 2
    assert "task.denoiser.dim: the recipe says 7 but the task supplies 32" in out.stderr
    out = show("task.conditioner.latent_dim=16")
    assert out.returncode == 2
    assert "task.conditioner.latent_dim: the recipe says 16 but the task supplies 32" in out.stderr


def test_eval_of_the_flow_checkpoint_prints_the_table(main_run):
    home, result, _ = main_run
    out = subprocess.run(
        [ZOO, "eval", str(result.run.best_checkpoint)],
        capture_output=True,
        text=True,
        env={**os.environ, "ZOO_HOME": str(home)},
    )
    assert out.returncode == 0, out.stderr
    assert (
        "heldout:" in out.stdout and "flow_gaussian" in out.stdout and "nearest_shape" in out.stdout
    )
    assert "iou ↑" in out.stdout and "chamfer ↓" in out.stdout
