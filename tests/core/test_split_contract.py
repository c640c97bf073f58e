"""What each system reads of its data, and when: it fits on train, chooses on val (``best.ckpt``
by a ``val/`` monitor) and reports test and ood_test, never reading those before its evaluation,
and never val or ood_val there. Every system's data has these splits (docs/EXPERIMENTS.md, "The
rule"); each datamodule's own tests check that their items are disjoint."""

from __future__ import annotations

import lightning as L
import pytest
from conftest import tiny

from zoo.data.split_data import SplitDataModule
from zoo.recipe import load_recipe
from zoo.registry import TASKS
from zoo.runs import fit
from zoo.systems.world_model.video_episodes import VideoDataModule

#: a system's main recipe whose data has test splits, and the required stages it fits first
SYSTEMS = {
    "shape_from_grasp": "recipes/cond_fm_contacts.yaml",  # the VAE and the warm-init stage
    "tactile_regression": "recipes/tactile_regression.yaml",  # the GASF features
    "world_model": "recipes/world_model_cascade.yaml",  # the stages before the last
    "voxel_ldm": "recipes/voxel_ldm_class.yaml",  # the voxel VAE and the classifier
    "pregrasp": "recipes/grasp_net.yaml",
}


@pytest.fixture
def reads(monkeypatch):
    """``(phase, split)`` of every split a datamodule hands out, ``phase`` being ``test``
    inside ``Trainer.test``, ``check`` inside the world model's check that the evaluated
    episodes are long enough for a rollout (it reads their lengths before training, so that a
    horizon too long fails before the fit, not after it) and ``fit`` elsewhere."""
    seen: list[tuple[str, str]] = []
    phase = ["fit"]
    split_of = SplitDataModule._split

    def recording(self, split):
        seen.append((phase[0], split))
        return split_of(self, split)

    def in_phase(name, method):
        def wrapped(self, *args, **kwargs):
            before, phase[0] = phase[0], name
            try:
                return method(self, *args, **kwargs)
            finally:
                phase[0] = before

        return wrapped

    monkeypatch.setattr(SplitDataModule, "_split", recording)
    monkeypatch.setattr(L.Trainer, "test", in_phase("test", L.Trainer.test))
    check = VideoDataModule.check_rollouts
    monkeypatch.setattr(VideoDataModule, "check_rollouts", in_phase("check", check))
    return seen


@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_a_fit_reads_train_and_val_and_reports_test_and_ood_test(system, reads, zoo_home):
    recipe = SYSTEMS[system]
    result = fit(load_recipe(recipe, tiny(recipe, pictures=False)))
    fitting = {split for phase, split in reads if phase == "fit"}
    reporting = {split for phase, split in reads if phase == "test"}
    checking = {split for phase, split in reads if phase == "check"}
    assert fitting == {"train", "val"}  # every stage alike
    assert checking <= {"test", "ood_test"}  # the world model's lengths, nothing else
    # baselines (retrieval, a random latent, the training mean) draw on train
    assert {"test", "ood_test"} <= reporting <= {"train", "test", "ood_test"}
    splits = {key.split("/")[0] for key in result.metrics["metrics"]}
    assert splits - {"test_difference", "ood_test_difference"} == {"test", "ood_test"}


def test_every_task_chooses_its_checkpoint_on_a_val_key():
    for name in TASKS.names():
        monitor = TASKS.get(name).monitor
        assert monitor.startswith("val/"), f"task/{name} picks best.ckpt by {monitor!r}"
