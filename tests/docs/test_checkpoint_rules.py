"""docs/EXPERIMENTS.md says which checkpoint each recipe reports: its table is what the recipes
say (a recipe that changes its validation schedule changes the table)."""

from __future__ import annotations

import re

from conftest import REPO

from zoo.recipe import load_recipe
from zoo.registry import TASKS


def documented() -> dict[str, tuple[str, str]]:
    text = (REPO / "docs" / "EXPERIMENTS.md").read_text()
    rows = re.findall(r"^\| `([\w.]+\.yaml)` \| ([^|]+) \| ([^|]+) \|$", text, flags=re.M)
    return {name: (validates.strip(), best.strip()) for name, validates, best in rows}


def rule(name: str) -> tuple[str, str]:
    """What the recipe's trainer and task say: when it validates, which weights it keeps."""
    recipe = load_recipe(REPO / "recipes" / name)
    trainer = recipe.cfg.get("trainer") or {}
    steps, interval = trainer.get("max_steps"), trainer.get("val_check_interval")
    if steps and interval == steps and trainer.get("check_val_every_n_epoch") is None:
        return f"once, at step {steps}", "the last weights"
    every = trainer.get("check_val_every_n_epoch") or 1
    monitor = TASKS.get(recipe.cfg["task"]["name"]).monitor
    return (
        "every epoch" if every == 1 else f"every {every} epochs",
        f"the best `{monitor}` of those",
    )


def test_every_main_recipe_has_its_checkpoint_rule_documented_as_it_is():
    table = documented()
    recipes = sorted(p.name for p in (REPO / "recipes").glob("*.yaml"))
    assert sorted(table) == recipes
    for name in recipes:
        assert table[name] == rule(name), name
