"""The validation curve: every validation's val/ scalars in the run folder's validation.csv,
the monitor's change over the last fifth of training in metrics.json, and a resumed fit that
writes the same curve as an uninterrupted one."""

from __future__ import annotations

import math

import lightning as L
import pytest
import torch
from conftest import QUIET_FIT, TINY_DATA, Crash, crash_at
from torch.utils.data import DataLoader, TensorDataset

from zoo.recipe import load_recipe
from zoo.runs import RunFolder, fit
from zoo.validation_curve import ValidationCurve
from zoo.validation_stats import CURVE_FILE, late_change, late_trend, read_curve

# 36 training shapes in batches of 4: 9 steps an epoch, a validation after each epoch
CURVED = [
    *TINY_DATA,
    "data.n_shapes=40",
    "trainer.max_steps=36",
    "trainer.check_val_every_n_epoch=1",
    "trainer.val_check_interval=1.0",
    *QUIET_FIT,
    "checkpoint_every=4",
    "task.pictures=false",
]


def test_late_change_is_the_range_from_the_last_validation_before_four_fifths():
    rows = [{"step": s, "val/x": v} for s, v in [(10, 0.1), (50, 0.5), (80, 0.62), (90, 0.6)]]
    rows.append({"step": 100, "val/x": 0.65})
    # 80 is the last at or before 0.8 x 100: the range of 0.62, 0.6, 0.65
    assert late_change(rows, "val/x") == pytest.approx(0.05)
    assert late_change(rows[:1], "val/x") is None  # one validation shows no trend
    assert late_change([{"step": 100, "val/x": 1.0}, {"step": 90, "val/x": 0.9}], "val/x") is None
    assert late_change([{"step": 5, "val/y": math.nan}, {"step": 9, "val/y": 1}], "val/y") is None


def test_late_trend_tells_a_rise_from_noise_that_the_range_counts_alike():
    steps = range(10, 101, 10)
    noisy = [{"step": s, "val/x": 0.6 + (0.03 if i % 2 else -0.03)} for i, s in enumerate(steps)]
    rising = [{"step": s, "val/x": s / 100} for s in steps]
    # both move 0.06 over the last fifth (from step 80 on) ...
    assert late_change(noisy, "val/x") == pytest.approx(0.06)
    assert late_change(rising, "val/x") == pytest.approx(0.2)
    # ... but the noisy one's mean over steps 90-100 is that of steps 70-80: it is flat
    assert late_trend(noisy, "val/x") == pytest.approx(0.0)
    assert late_trend(rising, "val/x") == pytest.approx((0.9 + 1.0) / 2 - (0.7 + 0.8) / 2)
    # no validation in the fifth before the last one: no trend
    assert late_trend([{"step": 10, "val/x": 0.1}, {"step": 100, "val/x": 0.5}], "val/x") is None


def test_a_fit_writes_its_curve_and_how_much_the_monitor_moved_at_the_end(zoo_home):
    messages: list[str] = []
    result = fit(load_recipe("recipes/vae_occupancy.yaml", CURVED), echo=messages.append)
    rows = read_curve(result.run.path / CURVE_FILE)
    assert [r["step"] for r in rows] == [9, 18, 27, 36]
    summary = result.metrics["validation_curve"]
    monitor = summary["monitor"]
    assert monitor.startswith("val/") and all(not math.isnan(r[monitor]) for r in rows)
    # 27 is the last validation at or before 0.8 x 36 = 28.8: the change is |v(27) - v(36)|
    assert summary["late_change"] == pytest.approx(abs(rows[2][monitor] - rows[3][monitor]))
    assert summary["validations"] == 4 and summary["file"] == CURVE_FILE
    # the last fifth (after 28.8) holds step 36, the fifth before (21.6 to 28.8) step 27
    assert summary["late_trend"] == pytest.approx(rows[3][monitor] - rows[2][monitor])
    assert any(f"{monitor} moved {summary['late_change']:.4f} over the last 20%" in m
               for m in messages)  # fmt: skip


def test_a_resumed_fit_writes_the_curve_of_an_uninterrupted_one(zoo_home, tmp_path, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", CURVED)
    straight = read_curve(fit(recipe).run.path / CURVE_FILE)
    monkeypatch.setenv("ZOO_HOME", str(tmp_path / "second-home"))
    with monkeypatch.context() as m:
        crash_at(m, 23)  # after the validations at 9 and 18; the last checkpoint is at 20
        with pytest.raises(Crash):
            fit(recipe)
    run = RunFolder.of(recipe)
    assert [r["step"] for r in read_curve(run.path / CURVE_FILE)] == [9, 18]
    resumed = read_curve(fit(recipe).run.path / CURVE_FILE)
    assert resumed == straight  # a resumed fit trains the same weights (test_resume.py)


class _LogsAtEpochEnd(L.LightningModule):
    """Logs the step it validated at in its own validation-epoch hook, as task/latent_flow logs
    val/iou and task/vt_clusters its monitor."""

    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(1))

    def training_step(self, batch, _):
        return (self.w - batch[0]).pow(2).mean()

    def validation_step(self, batch, _):
        self.log("val/loss", (self.w - batch[0]).pow(2).mean())

    def on_validation_epoch_end(self) -> None:
        self.log("val/step_seen", float(self.global_step))

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)


def test_what_a_task_logs_at_the_validation_epochs_end_lands_in_its_own_row(tmp_path):
    data = DataLoader(TensorDataset(torch.randn(8, 1)), batch_size=2)
    trainer = L.Trainer(
        max_steps=12, callbacks=[ValidationCurve(tmp_path / CURVE_FILE)], logger=False,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
        accelerator="cpu",
    )  # fmt: skip
    trainer.fit(_LogsAtEpochEnd(), data, data)
    rows = read_curve(tmp_path / CURVE_FILE)
    assert [r["step"] for r in rows] == [4, 8, 12]
    assert [r["val/step_seen"] for r in rows] == [4, 8, 12]  # not one validation late
