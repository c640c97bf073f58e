"""Every recipe's stage hashes are the committed ones: a moved hash orphans the finished runs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))
from stage_hashes import FIXTURE, all_stage_hashes  # noqa: E402


def test_every_recipe_keeps_its_committed_stage_hashes():
    committed = json.loads(FIXTURE.read_text())
    now = all_stage_hashes()
    assert sorted(now) == sorted(committed), "a recipe was added or removed: regenerate the fixture"
    moved = {
        f"{recipe} {stage or '(top)'}": (committed[recipe].get(stage), now[recipe][stage])
        for recipe in now
        for stage in now[recipe]
        if committed[recipe].get(stage) != now[recipe][stage]
    }
    assert not moved, (
        f"stage hashes moved (committed, now): {moved}; if the change means to move them, "
        "regenerate tests/fixtures/stage_hashes.json in a commit that says why"
    )


def test_the_fixture_holds_the_main_job_and_a_paper_recipe():
    committed = json.loads(FIXTURE.read_text())
    assert {"", "requires.vae", "requires.warm"} <= set(committed["recipes/cond_fm_contacts.yaml"])
    assert "recipes/paper/cond_fm_contacts.yaml" in committed


@pytest.mark.parametrize("recipe", ["recipes/cond_fm_contacts.yaml"])
def test_an_override_moves_the_hash_the_fixture_would_catch(recipe):
    from zoo.recipe import load_recipe

    assert load_recipe(recipe, ["task.lr=0.123"]).hash != load_recipe(recipe).hash
