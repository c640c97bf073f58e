"""What the main job reads of its data, and when: it fits on train, chooses on val (the last
step's validation picks ``best.ckpt``) and reports test and ood_test, never reading those
before its evaluation, and never val or ood_val there."""

from __future__ import annotations

import lightning as L
import pytest
from conftest import tiny

from zoo.recipe import load_recipe
from zoo.registry import TASKS
from zoo.runs import fit
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule

MAIN = "recipes/cond_fm_contacts.yaml"


@pytest.fixture
def reads(monkeypatch):
    """``(phase, split)`` of every split the grasp data hands out, ``phase`` being ``test``
    inside ``Trainer.test`` and ``fit`` elsewhere."""
    seen: list[tuple[str, str]] = []
    phase = ["fit"]
    split_of, test = GraspDataModule._split, L.Trainer.test

    def recording(self, split):
        seen.append((phase[0], split))
        return split_of(self, split)

    def testing(self, *args, **kwargs):
        phase[0] = "test"
        try:
            return test(self, *args, **kwargs)
        finally:
            phase[0] = "fit"

    monkeypatch.setattr(GraspDataModule, "_split", recording)
    monkeypatch.setattr(L.Trainer, "test", testing)
    return seen


def test_the_main_job_fits_on_train_and_val_and_reports_test_and_ood_test(reads, zoo_home):
    result = fit(load_recipe(MAIN, tiny(MAIN, pictures=False)))
    fitting = {split for phase, split in reads if phase == "fit"}
    reporting = {split for phase, split in reads if phase == "test"}
    assert fitting == {"train", "val"}  # the VAE, the warm-init and the flow stages alike
    # retrieval and the random latent draw from train; nothing is chosen at this point
    assert {"test", "ood_test"} <= reporting <= {"train", "test", "ood_test"}
    splits = {key.split("/")[0] for key in result.metrics["metrics"]}
    assert splits == {"test", "ood_test", "test_difference", "ood_test_difference"}


def test_every_task_chooses_its_checkpoint_on_a_val_key():
    for name in TASKS.names():
        monitor = TASKS.get(name).monitor
        assert monitor.startswith("val/"), f"task/{name} picks best.ckpt by {monitor!r}"
