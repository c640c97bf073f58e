"""The table of required stages: checked when a recipe is composed, loaded before training.

It runs on the committed tiny runs (``tests/fixtures/runs/``): a flow model over its VAE and a
GAN over its clusters, regressor and feature extractor.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import REPO

from zoo.checkpoint import load, read_checkpoint
from zoo.errors import RecipeError
from zoo.tasks import Task
from zoo.tasks.required_stages import RequiredStage

RUNS = REPO / "tests" / "fixtures" / "runs"


def best(recipe: str) -> Path:
    (path,) = (RUNS / recipe).glob("*/checkpoints/best.ckpt")
    return path


@pytest.fixture
def flow():
    """The main job's flow model at tiny size, compared with nothing, its VAE's weights
    scrambled."""
    task = load(best("cond_fm_contacts"))
    task.compare_with = []
    with torch.no_grad():
        for p in task.vae.parameters():
            p.add_(1.0)
    task.vae.train().requires_grad_(True)
    return task


def test_a_weights_row_loads_the_stages_weights_and_freezes_them(flow):
    flow.use_requirements({"vae": best("vae_occupancy")})
    saved = read_checkpoint(best("vae_occupancy"))["state_dict"]
    for name, value in flow.vae.state_dict().items():
        assert torch.equal(value, saved[f"vae.{name}"]), name
    assert not flow.vae.training
    assert not any(p.requires_grad for p in flow.vae.parameters())
    assert flow.required_checkpoints == {"vae": best("vae_occupancy")}


def test_a_stage_of_another_task_is_refused_by_name(flow):
    with pytest.raises(
        RecipeError, match=r"requires.vae .* is a VoxelVAETask stage, not a VAETask"
    ):
        flow.use_requirements({"vae": best("voxel_vae")})


def test_a_missing_stage_is_refused_with_the_rows_advice(flow):
    with pytest.raises(RecipeError, match=r"requires the stage 'vae' .*recipes/vae_occupancy"):
        flow.check_requirements(set())
    flow.check_requirements({"vae"})


def test_a_task_row_puts_the_trained_task_at_its_key(flow):
    flow.compare_with = ["warm"]
    (warm,) = [r for r in flow.required_stages() if r.stage == "warm"]
    assert (warm.load, warm.evaluation, warm.into, warm.key) == ("task", True, "compared", "warm")
    assert flow.evaluation_requirements() == ["warm"]
    flow.use_evaluation_requirements({"warm": best("cond_fm_contacts_warm")})
    assert type(flow.compared["warm"]) is type(flow)
    assert not flow.compared["warm"].training


def test_weights_that_do_not_fit_name_the_first_difference():
    class Tiny(Task):
        def __init__(self) -> None:
            super().__init__()
            self.vae = torch.nn.Linear(2, 3)

        def required_stages(self) -> list[RequiredStage]:
            from zoo.systems.shape_from_grasp.vae import VAETask

            return [RequiredStage("vae", VAETask, "weights", into="vae", prefix="vae.")]

    with pytest.raises(RecipeError, match=r"do not fit vae \(first difference: 'weight'\)"):
        Tiny().use_requirements({"vae": best("vae_occupancy")})


def test_a_row_must_say_what_it_loads():
    with pytest.raises(ValueError, match="use 'weights', 'task' or 'checkpoint'"):
        RequiredStage("vae", Task, "everything")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="name its `into`"):
        RequiredStage("other", Task, "task")
