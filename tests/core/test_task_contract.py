"""What a task declares to zoo: its monitor and mode, and that one training step is one batch."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import pytest
import torch
from conftest import make_distribution
from torch import nn
from torch.utils.data import DataLoader

from zoo.checkpoint import read_checkpoint
from zoo.errors import RecipeError
from zoo.recipe import load_recipe
from zoo.registry import reset_discovery
from zoo.runs import fit
from zoo.tasks import Task


class Ones(L.LightningDataModule):
    """One batch of ones an epoch, for every split."""

    def _loader(self) -> DataLoader:
        return DataLoader(torch.ones(4, 1), batch_size=4)

    def train_dataloader(self) -> DataLoader:
        return self._loader()

    def val_dataloader(self) -> DataLoader:
        return self._loader()

    def test_dataloader(self) -> DataLoader:
        return self._loader()


class CriticAndGenerator(Task):
    """Two optimizers stepped by hand, ``n_critic`` critic steps and one generator step a batch
    (a WGAN's loop); its score peaks after ``best_step`` batches, and higher is better."""

    stage = "gan"
    monitor = "val/score"
    monitor_mode = "max"

    def __init__(self, n_critic: int = 3, best_step: int = 2) -> None:
        super().__init__()
        self.automatic_optimization = False
        self.n_critic = n_critic
        self.best_step = best_step
        self.critic, self.generator = nn.Linear(1, 1), nn.Linear(1, 1)
        self.batches_trained = 0

    def training_step(self, batch: torch.Tensor, batch_idx: int) -> None:
        opt_critic, opt_generator = self.optimizers()
        for _ in range(self.n_critic):
            opt_critic.zero_grad()
            self.manual_backward(self.critic(batch).pow(2).mean())
            opt_critic.step()
        opt_generator.zero_grad()
        self.manual_backward(self.generator(batch).pow(2).mean())
        opt_generator.step()
        self.batches_trained += 1

    def validation_step(self, batch: torch.Tensor, batch_idx: int) -> None:
        self.log("val/score", -float((self.global_step - self.best_step) ** 2))

    def test_step(self, batch: torch.Tensor, batch_idx: int) -> None:
        self.log("test/one", 1.0)

    def configure_optimizers(self) -> list[torch.optim.Optimizer]:
        return [
            torch.optim.SGD(self.critic.parameters(), lr=0.1),
            torch.optim.SGD(self.generator.parameters(), lr=0.1),
        ]


class Sideways(CriticAndGenerator):
    monitor_mode = "sideways"  # type: ignore[assignment]


@pytest.fixture(autouse=True)
def registered(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """This module's task and datamodule, as a plugin names them (gone after each test)."""
    points = (
        f"datamodule/test_ones = {__name__}:Ones\n"
        f"task/test_critic_and_generator = {__name__}:CriticAndGenerator\n"
        f"task/test_sideways = {__name__}:Sideways"
    )
    make_distribution(tmp_path / "site", "taskcontract", points, code=None)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reset_discovery()
    yield
    monkeypatch.undo()
    reset_discovery()


def recipe_file(tmp_path: Path, task: str) -> Path:
    path = tmp_path / "gan.yaml"
    path.write_text(
        f"data: {{name: test_ones}}\ntask: {{name: {task}}}\n"
        "trainer: {max_steps: 5, accelerator: cpu, enable_progress_bar: false,"
        " enable_model_summary: false, check_val_every_n_epoch: 1}\n"
        "logger: none\ncheckpoint_every: 2\n"
    )
    return path


def test_a_step_is_a_batch_and_the_best_checkpoint_follows_the_monitor_mode(tmp_path, zoo_home):
    result = fit(load_recipe(recipe_file(tmp_path, "test_critic_and_generator")))
    # 5 batches of 4 optimizer steps each: max_steps and checkpoint_every count the batches
    assert result.metrics["steps"] == 5
    last = read_checkpoint(result.run.last_checkpoint)
    assert last["global_step"] == 4  # every 2 batches: after batches 2 and 4
    # the highest val/score (mode max), reached after 2 batches, picks best.ckpt
    assert read_checkpoint(result.run.best_checkpoint)["global_step"] == 2
    assert result.metrics["metrics"]["test/one"] == 1.0


def test_a_monitor_mode_other_than_min_or_max_is_refused(tmp_path, zoo_home):
    with pytest.raises(RecipeError, match="monitor_mode 'sideways'; a task's monitor_mode is"):
        fit(load_recipe(recipe_file(tmp_path, "test_sideways")))


@pytest.mark.parametrize(
    "name", ["latent_flow", "voxel_ldm", "gasf_gan", "world_model", "grasp_net"]
)
def test_a_task_refuses_a_datamodule_class_without_what_it_reads(name):
    from zoo.registry import TASKS

    task = TASKS.get(name)
    assert task.datamodule_needs, f"task/{name} declares nothing it reads of its data"
    with pytest.raises(RecipeError, match=rf"task/{name} reads .* the data node's Ones lacks"):
        task.check_datamodule_class(Ones, name)


def test_composing_a_recipe_on_data_of_another_system_names_what_the_data_lacks(zoo_home):
    from conftest import TINY_DATA

    from zoo.runs import compose

    recipe = load_recipe("recipes/voxel_classifier.yaml", ["data={name: grasps}", *TINY_DATA])
    with pytest.raises(
        RecipeError, match=r"task/voxel_\w+ reads occupancy grids .* GraspDataModule lacks grids"
    ):
        compose(recipe)
