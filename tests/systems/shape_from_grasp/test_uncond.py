"""Unconditional latent generation (Table II) and evaluation settings of `zoo eval`."""

from __future__ import annotations

import json

import pytest
from conftest import tiny, zoo_at

from zoo.recipe import load_recipe
from zoo.runs import fit

UNCOND = "recipes/seed000/table2/uncond_resmlp_fm.yaml"


@pytest.fixture(scope="module")
def uncond_run(tmp_path_factory, shared_cache):
    home = tmp_path_factory.mktemp("uncond-home")
    mp = pytest.MonkeyPatch()
    mp.setenv("ZOO_HOME", str(home))
    mp.setenv("ZOO_CACHE", str(shared_cache))
    try:
        yield home, fit(load_recipe(UNCOND, [*tiny(UNCOND), "data.n_shapes=60"]))
    finally:
        mp.undo()


def test_unconditional_run_reports_generative_metrics_only(uncond_run):
    _, result = uncond_run
    metrics = result.metrics["metrics"]
    assert result.metrics["row"] == "flow_gaussian"
    assert {k.split("/")[-1] for k in metrics} == {"mmd2", "coverage", "density"}
    assert {k.split("/")[1] for k in metrics} == {"flow_gaussian", "vae_recon", "random_latent"}
    assert metrics["test/vae_recon/coverage"] == 1.0  # the test latents against themselves


def test_eval_takes_task_settings_and_records_them(uncond_run):
    home, result = uncond_run
    checkpoint = str(result.run.best_checkpoint)
    done = zoo_at(home, "eval", checkpoint, "task.sample_steps=3", "task.baselines=false")
    assert done.returncode == 0, done.stderr
    assert "flow_gaussian" in done.stdout and "random_latent" not in done.stdout
    bad = zoo_at(home, "eval", checkpoint, "task.sample_stesp=3")
    assert bad.returncode == 2 and "did you mean 'sample_steps'" in bad.stderr
    assert bad.stderr.count("\n") == 1


def test_metrics_json_says_how_to_read_it(uncond_run):
    _, result = uncond_run
    saved = json.loads(result.run.metrics_file.read_text())
    assert saved["higher_is_better"]["coverage"] is True
    assert saved["higher_is_better"]["mmd2"] is False
