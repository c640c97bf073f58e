"""Recipes: inheritance, overrides, required stages, links, hashes and their errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from zoo.errors import RecipeError
from zoo.recipe import artifact_hash, load_recipe


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


@pytest.fixture
def recipes(tmp_path: Path) -> Path:
    write(
        tmp_path / "base.yaml",
        "name: base\nseed: 1\ndata: {name: grasps, n_shapes: 10}\ntask: {name: vae, lr: 0.1}\nlogger: csv\n",
    )
    write(tmp_path / "child.yaml", "base: [base.yaml]\ntask: {lr: 0.2}\ntrainer: {max_steps: 5}\n")
    write(
        tmp_path / "sub" / "flow.yaml",
        "requires: {vae: child.yaml}\ndata: ${requires.vae.data}\n"
        "task: {name: vae, vae: {name: occupancy, latent_dim: '${requires.vae.task.lr}'}}\n",
    )
    return tmp_path


def test_base_merges_and_child_wins(recipes):
    r = load_recipe(recipes / "child.yaml")
    assert r.name == "child"  # the base's name does not name the child
    assert r.cfg["seed"] == 1 and r.cfg["task"] == {"name": "vae", "lr": 0.2}
    assert r.cfg["trainer"] == {"max_steps": 5}


def test_dotted_overrides_parse_values(recipes):
    r = load_recipe(
        recipes / "child.yaml", ["task.lr=1e-4", "task.flag=true", "data.families=[box]"]
    )
    assert r.cfg["task"]["lr"] == 1e-4 and r.cfg["task"]["flag"] is True
    assert r.cfg["data"]["families"] == ["box"]


def test_requires_expands_resolves_links_and_takes_overrides(recipes, monkeypatch):
    monkeypatch.chdir(recipes)  # sub/flow.yaml finds child.yaml one folder up
    r = load_recipe(Path("sub/flow.yaml"), ["requires.vae.task.lr=0.5"])
    assert r.requires["vae"].name == "child"
    assert r.requires["vae"].cfg["task"]["lr"] == 0.5
    assert r.cfg["task"]["vae"]["latent_dim"] == 0.5  # linked once, follows the override
    assert r.cfg["data"] == r.requires["vae"].cfg["data"]


def test_hash_ignores_how_a_run_is_carried_out_but_not_what_it_produces(recipes):
    r = load_recipe(recipes / "child.yaml")
    same = load_recipe(
        recipes / "child.yaml",
        ["logger=none", "trainer.devices=2", "trainer.accelerator=gpu", "name=other"],
    )
    assert same.hash == r.hash
    assert load_recipe(recipes / "child.yaml", ["task.lr=0.3"]).hash != r.hash
    assert load_recipe(recipes / "child.yaml", ["trainer.max_steps=6"]).hash != r.hash


def test_required_stage_enters_the_hash_through_its_own_hash(recipes, monkeypatch):
    monkeypatch.chdir(recipes)
    a = load_recipe(Path("sub/flow.yaml"))
    b = load_recipe(Path("sub/flow.yaml"), ["requires.vae.logger=none"])
    c = load_recipe(Path("sub/flow.yaml"), ["requires.vae.seed=2"])
    assert a.hash == b.hash != c.hash
    assert artifact_hash(a.requires["vae"].cfg) == a.requires["vae"].hash


@pytest.mark.parametrize(
    "text, message",
    [
        ("task: {name: vae\n", r"malformed YAML at line \d+"),
        ("- a\n- b\n", "must be a YAML mapping"),
        (
            "data: {name: grasps}\ntask: {name: vae}\ntrainr: {}\n",
            "unknown section 'trainr'; did you mean 'trainer'",
        ),
        ("data: {name: grasps}\n", "needs a `task:` node"),
        (
            "data: {name: grasps}\ntask: {name: vae}\nlogger: tensorboard\n",
            "logger must be one of wandb, csv, none",
        ),
        ("data: {name: grasps}\ntask: {name: vae, lr: '${task.missing}'}\n", "missing"),
        ("base: [nowhere.yaml]\n", "recipe file not found: nowhere.yaml"),
    ],
)
def test_bad_recipes_say_what_to_change(tmp_path, text, message):
    path = write(tmp_path / "bad.yaml", text)
    with pytest.raises(RecipeError, match=message):
        load_recipe(path)


def test_bad_overrides(recipes):
    with pytest.raises(RecipeError, match="must look like section.key=value"):
        load_recipe(recipes / "child.yaml", ["task.lr"])
    with pytest.raises(RecipeError, match="unknown section 'tsk'; did you mean 'task'"):
        load_recipe(recipes / "child.yaml", ["tsk.lr=1"])


def test_inheritance_loop_is_reported(tmp_path):
    write(tmp_path / "a.yaml", "base: [b.yaml]\n")
    write(tmp_path / "b.yaml", "base: [a.yaml]\n")
    with pytest.raises(RecipeError, match="inheritance loops"):
        load_recipe(tmp_path / "a.yaml")


def test_missing_recipe_file():
    with pytest.raises(RecipeError, match="recipe file not found: no/such.yaml"):
        load_recipe("no/such.yaml")


def test_override_through_a_link_changes_the_linked_value_in_its_own_stage(recipes, monkeypatch):
    monkeypatch.chdir(recipes)
    r = load_recipe(Path("sub/flow.yaml"), ["data.n_shapes=99", "task.vae.latent_dim=0.25"])
    assert r.requires["vae"].cfg["data"]["n_shapes"] == 99 == r.cfg["data"]["n_shapes"]
    # the named key is itself a link: the override replaces it, the link's target stays
    assert r.cfg["task"]["vae"]["latent_dim"] == 0.25 and r.requires["vae"].cfg["task"]["lr"] == 0.2


def test_stages_are_shared_by_name_and_resolve_in_their_own_scope(recipes):
    write(
        recipes / "uses_base.yaml",
        "requires: {vae: base.yaml}\ndata: ${requires.vae.data}\ntask: {name: vae, lr: '${requires.vae.task.lr}'}\n",
    )
    write(
        recipes / "top.yaml",
        "requires: {vae: child.yaml, other: uses_base.yaml}\ndata: {name: grasps}\ntask: {name: vae, lr: 9}\n",
    )
    r = load_recipe(recipes / "top.yaml", ["requires.vae.task.lr=0.7"])
    other = r.requires["other"]
    assert other.requires["vae"].cfg == r.requires["vae"].cfg  # one VAE in the pipeline
    assert other.cfg["task"]["lr"] == 0.7  # its link resolved in its own scope, to the shared VAE
    assert r.cfg["task"]["lr"] == 9
    with pytest.raises(RecipeError, match="requires no stage 'vea'"):
        load_recipe(recipes / "top.yaml", ["requires.vea.task.lr=1"])


def test_a_base_node_naming_another_component_is_replaced_whole(tmp_path):
    (tmp_path / "parent.yaml").write_text(
        "data: {name: grasps}\n"
        "task: {name: vae, vae: {name: occupancy, encoding: {name: sinusoidal, n_freqs: 4}}}\n"
    )
    (tmp_path / "same.yaml").write_text(
        "base: [parent.yaml]\ntask: {vae: {encoding: {name: sinusoidal, include_input: false}}}\n"
    )
    (tmp_path / "other.yaml").write_text(
        "base: [parent.yaml]\ntask: {vae: {encoding: {name: fourier, n_features: 8}}}\n"
    )
    same = load_recipe(tmp_path / "same.yaml").cfg["task"]["vae"]["encoding"]
    assert same == {"name": "sinusoidal", "n_freqs": 4, "include_input": False}  # merged
    other = load_recipe(tmp_path / "other.yaml").cfg["task"]["vae"]["encoding"]
    assert other == {"name": "fourier", "n_features": 8}  # n_freqs was sinusoidal's


def test_an_override_of_a_link_replaces_it_and_its_target_stays():
    """``val_check_interval: ${trainer.max_steps}``: overriding the interval replaces the link
    (it wrote through to max_steps before, and failed on a float); overriding max_steps alone
    moves the validation with it."""
    recipe = "recipes/vae_occupancy.yaml"
    own = load_recipe(recipe, ["trainer.val_check_interval=1.0"]).cfg["trainer"]
    assert own["val_check_interval"] == 1.0 and own["max_steps"] == 2400
    moved = load_recipe(recipe, ["trainer.max_steps=7"]).cfg["trainer"]
    assert moved["val_check_interval"] == 7 and moved["max_steps"] == 7
    # a link above the named key is still followed: the flow stage's data is the VAE's
    linked = load_recipe("recipes/cond_fm_contacts.yaml", ["data.n_shapes=40"])
    assert linked.requires["vae"].cfg["data"]["n_shapes"] == 40


def test_zoo_show_takes_an_override_of_a_linked_trainer_setting(capsys):
    from zoo.cli import main

    assert main(["show", "recipes/vae_occupancy.yaml", "trainer.val_check_interval=1.0"]) == 0
    assert "val_check_interval: 1.0" in capsys.readouterr().out


def test_an_override_under_a_replaced_link_changes_the_new_node_only():
    """``data={...}`` replaces the link to the VAE's data; a later ``data.n_shapes`` changes
    the new node, and the VAE keeps its own data."""
    vae = load_recipe("recipes/cond_fm_contacts.yaml").requires["vae"].cfg["data"]["n_shapes"]
    r = load_recipe("recipes/cond_fm_contacts.yaml", ["data={name: grasps}", "data.n_shapes=40"])
    assert r.cfg["data"] == {"name": "grasps", "n_shapes": 40}
    assert r.requires["vae"].cfg["data"]["n_shapes"] == vae != 40


def test_a_seed_reaches_every_required_stage_once_and_the_data_stays_fixed():
    base = load_recipe("recipes/cond_fm_contacts.yaml")
    seeded = load_recipe("recipes/cond_fm_contacts.yaml", ["seed=2"])
    vae, warm = seeded.requires["vae"], seeded.requires["warm"]
    assert seeded.seed == vae.seed == warm.seed == 2
    assert warm.requires["vae"] is vae  # one VAE for the pipeline, reseeded once
    assert vae.hash != base.requires["vae"].hash and seeded.hash != base.hash
    assert vae.cfg["data"] == base.requires["vae"].cfg["data"]  # data.seed is not the seed
    own = load_recipe("recipes/cond_fm_contacts.yaml", ["seed=2", "requires.vae.seed=5"])
    assert own.requires["vae"].seed == 5 and own.requires["warm"].seed == 2


def test_a_stage_with_a_seed_of_its_own_is_the_same_network_for_every_seed():
    """The GASF features an FID is measured in: ``{recipe: PATH, seed: 0}`` under ``requires``
    keeps that stage at seed 0 whatever the recipe's seed (an override still reaches it)."""
    base = load_recipe("recipes/vision_to_touch.yaml")
    seeded = load_recipe("recipes/vision_to_touch.yaml", ["seed=2"])
    assert seeded.requires["features"].hash == base.requires["features"].hash
    assert seeded.requires["regression"].requires["features"] is seeded.requires["features"]
    assert seeded.requires["regression"].seed == seeded.requires["clusters"].seed == 2
    moved = load_recipe("recipes/vision_to_touch.yaml", ["seed=2", "requires.features.seed=4"])
    assert moved.requires["features"].seed == 4


def test_a_requires_entry_that_is_neither_a_path_nor_a_pinned_stage_is_refused(tmp_path):
    (tmp_path / "stage.yaml").write_text("seed: 0\ntask: {name: vae}\n")
    bad = tmp_path / "top.yaml"
    bad.write_text("requires: {vae: {recipe: stage.yaml, seed: one}}\ntask: {name: vae}\n")
    with pytest.raises(RecipeError, match=r"requires.vae must be the path of a recipe file, or"):
        load_recipe(bad)
