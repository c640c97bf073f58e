"""A finished run is reused only while the data it read is the data its recipe reads: a run
records its data's cache entry, format and generator versions and checksum (``data.json``), and
``zoo fit --refit`` fits stages again on demand."""

from __future__ import annotations

import hashlib
import json

from conftest import TINY, tiny, zoo_in_process

from zoo.recipe import load_recipe
from zoo.runs import compose, fit
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule

VAE = "recipes/vae_occupancy.yaml"
WARM = "recipes/cond_fm_contacts_warm.yaml"  # requires the VAE
WARM_TINY = tiny(WARM, pictures=False)


def test_a_run_records_the_data_it_read(zoo_home):
    recipe = load_recipe(VAE, [*TINY, "task.pictures=0"])
    result = fit(recipe)
    record = json.loads(result.run.data_file.read_text())["data"]
    entry = compose(recipe).datamodule.cache.folder
    meta = (entry / "meta.json").read_bytes()
    assert record == {
        "entry": entry.name,
        "format": 2,
        "generator": 2,
        "checksum": hashlib.sha256(meta).hexdigest()[:16],
    }


def test_a_run_whose_generator_changed_is_fitted_again_saying_why(zoo_home, monkeypatch):
    recipe = load_recipe(VAE, [*TINY, "task.pictures=0"])
    first = fit(recipe)
    before = json.loads(first.run.data_file.read_text())["data"]
    monkeypatch.setattr(GraspDataModule, "generator_version", 3)
    messages: list[str] = []
    again = fit(recipe, echo=messages.append)
    assert again.trained
    (line,) = [m for m in messages if "stale" in m]
    assert "generator version was 2, now 3; fitting it again" in line
    record = json.loads(again.run.data_file.read_text())["data"]
    assert record["generator"] == 3
    assert record["entry"] != before["entry"]  # a later generator version: another entry
    messages.clear()
    assert not fit(recipe, echo=messages.append).trained  # now current: reused
    assert any("already finished" in m for m in messages)


def test_a_required_stage_whose_data_changed_is_fitted_again(zoo_home):
    recipe = load_recipe(WARM, WARM_TINY)
    fit(recipe)
    (vae_run,) = (zoo_home / "runs" / "vae_occupancy").iterdir()
    record = json.loads((vae_run / "data.json").read_text())
    record["data"]["checksum"] = "0" * 16  # as if its cache entry had been made with other data
    (vae_run / "data.json").write_text(json.dumps(record))
    messages: list[str] = []
    fit(recipe, fresh=True, echo=messages.append)
    assert any(
        m.startswith("requires.vae: the finished vae_occupancy run") and "other contents" in m
        for m in messages
    ), messages


def test_refit_fits_the_named_stage_and_those_that_require_it(zoo_home):
    recipe = load_recipe(WARM, WARM_TINY)
    fit(recipe)
    messages: list[str] = []
    result = fit(recipe, refit=["vae"], echo=messages.append)
    assert "requires.vae: fitting vae_occupancy again (--refit names it)" in messages, messages
    assert result.trained  # it trained on the VAE's old weights
    messages.clear()
    result = fit(recipe, refit=["cond_fm_contacts_warm"], echo=messages.append)
    assert result.trained and any(m.startswith("requires.vae: reusing") for m in messages)
    messages.clear()
    result = fit(recipe, refit=True, echo=messages.append)
    assert result.trained and "requires.vae: fitting vae_occupancy again (--refit)" in messages


def test_zoo_fit_refuses_a_refit_name_that_is_no_stage(zoo_home):
    done = zoo_in_process("fit", WARM, *WARM_TINY, "--refit", "vea")
    assert done.returncode == 2
    assert "--refit vea names no stage of this recipe (its stages: " in done.stderr
