"""Fitting stages: run folders, reuse by hash, required stages and checkpoints."""

from __future__ import annotations

from pathlib import Path

import torch
from conftest import TINY

import zoo
from zoo.checkpoint import read_checkpoint
from zoo.recipe import Recipe, load_recipe
from zoo.runs import fit


def test_fit_writes_the_run_and_a_second_fit_reports_it(zoo_home):
    recipe = load_recipe("recipes/vae_occupancy.yaml", TINY)
    messages: list[str] = []
    result = fit(recipe, echo=messages.append)
    run = result.run.path
    assert run == zoo_home / "runs" / "vae_occupancy" / recipe.hash
    assert Recipe.from_yaml((run / "recipe.yaml").read_text()).cfg == recipe.cfg
    metrics = result.metrics["metrics"]
    for key in (
        "test/bce",
        "test/kl",
        "test/iou",
        "test/iou_random_latent",
        "ood_test/iou",
        "ood_test/iou_random_latent",
    ):
        assert 0 <= metrics[key] < 10, key
    assert result.metrics["steps"] == 3
    for key in ("test/sigma_spread", "test/entropy", "ood_test/entropy"):
        assert 0 <= metrics[key] < 1, key
    for picture in ("latent_interpolation.png", "latent_tsne.png"):  # Fig. 3 and the t-SNE
        assert (run / "pictures" / picture).stat().st_size > 2_000, picture
    again = fit(recipe, echo=messages.append)
    assert not again.trained and again.metrics == result.metrics
    assert any("already finished" in m for m in messages)
    fresh = fit(recipe, fresh=True, echo=messages.append)
    assert fresh.trained


def test_checkpoint_carries_recipe_and_rebuilds_the_task(zoo_home):
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*TINY, "task.vae.hidden=16"])
    result = fit(recipe)
    ckpt = read_checkpoint(result.run.best_checkpoint)
    assert ckpt["zoo"]["hash"] == recipe.hash and ckpt["zoo"]["stage"] == "vae"
    task = zoo.load(result.run.best_checkpoint)
    assert task.vae.encoder[0].out_features == 16
    for key, value in task.state_dict().items():
        assert torch.equal(value, ckpt["state_dict"][key]), key
    points = torch.rand(2, 20, 3) - 0.5
    mu, _ = task.vae.encode(points, points[..., 0] > 0)
    assert mu.shape == (2, 32)


def test_required_stage_is_fitted_first_then_reused(tmp_path: Path, zoo_home):
    vae_recipe = Path("recipes/vae_occupancy.yaml").resolve()
    (tmp_path / "needs_vae.yaml").write_text(
        f"requires: {{vae: {vae_recipe}}}\n"
        "data: ${requires.vae.data}\n"
        "task: {name: vae, vae: {name: occupancy, latent_dim: '${requires.vae.task.vae.latent_dim}', hidden: 8, layers: 1}}\n"
        "trainer: ${requires.vae.trainer}\nlogger: none\n"
    )
    overrides = [f"requires.vae.{o}" for o in TINY]
    messages: list[str] = []
    first = fit(load_recipe(tmp_path / "needs_vae.yaml", overrides), echo=messages.append)
    assert any(
        "requires.vae: no finished vae_occupancy run" in m and "fitting it first" in m
        for m in messages
    )
    assert first.trained
    messages.clear()
    second = fit(
        load_recipe(tmp_path / "needs_vae.yaml", [*overrides, "task.vae.hidden=12"]),
        echo=messages.append,
    )
    assert any("requires.vae: reusing vae_occupancy run" in m for m in messages)
    assert second.trained and second.run.path != first.run.path
    assert first.metrics["metrics"].keys() == second.metrics["metrics"].keys()
    messages.clear()  # a seed reaches the required stage: its VAE is fitted at that seed
    fit(load_recipe(tmp_path / "needs_vae.yaml", [*overrides, "seed=5"]), echo=messages.append)
    assert any("requires.vae: no finished vae_occupancy run" in m for m in messages)
