"""Runs that survive crashes and kills: resume with equal results, determinism, non-finite
losses, unwritable or full disks, and no half-written run folders."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
import torch
from conftest import QUIET_FIT, REPO, TINY_DATA, ZOO, Crash, crash_at, kill_after_first_checkpoint

import zoo.callbacks
from zoo.cli import main
from zoo.errors import ZooError
from zoo.recipe import load_recipe
from zoo.runs import RunFolder, fit
from zoo.systems.shape_from_grasp.vae import VAETask

# 36 training shapes in batches of 4: 9 steps an epoch, a resumable checkpoint every 4 steps,
# no validation during training (so the tested weights are the final ones).
RESUMABLE = [
    *TINY_DATA,
    "data.n_shapes=40",
    "trainer.max_steps=24",
    "trainer.check_val_every_n_epoch=100",
    "trainer.val_check_interval=1.0",  # the recipe validates by steps, at its last one
    *QUIET_FIT,
    "checkpoint_every=4",
    "task.pictures=false",
]


def _fit_crashing_at(recipe, step: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Fit ``recipe`` until it crashes before optimizer step ``step``."""
    with monkeypatch.context() as m:
        crash_at(m, step)
        with pytest.raises(Crash):
            fit(recipe)


def _weights(run: RunFolder) -> dict[str, torch.Tensor]:
    return torch.load(run.best_checkpoint, map_location="cpu", weights_only=True)["state_dict"]


def test_a_crashed_run_resumes_mid_epoch_and_ends_as_an_uninterrupted_one(
    zoo_home, tmp_path, monkeypatch
):
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    straight = fit(recipe)
    monkeypatch.setenv("ZOO_HOME", str(tmp_path / "second-home"))
    _fit_crashing_at(
        recipe, 13, monkeypatch
    )  # epoch 1, batch 4: the last checkpoint is at step 12, mid-epoch
    run = RunFolder.of(recipe)
    assert run.last_checkpoint.is_file() and not run.finished
    messages: list[str] = []
    resumed = fit(recipe, echo=messages.append)
    assert any("resuming" in m and "last.ckpt" in m for m in messages)
    assert resumed.metrics["resumed_from_step"] == 12 and resumed.metrics["steps"] == 24
    assert resumed.metrics["metrics"] == straight.metrics["metrics"]
    for key, value in _weights(straight.run).items():
        assert torch.equal(value, _weights(resumed.run)[key]), key


def test_fresh_starts_over_instead_of_resuming(zoo_home, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    _fit_crashing_at(recipe, 5, monkeypatch)
    messages: list[str] = []
    result = fit(recipe, fresh=True, echo=messages.append)
    assert result.metrics["resumed_from_step"] is None
    assert any("starting" in m and "over (--fresh)" in m for m in messages)


def test_a_failure_before_the_first_checkpoint_leaves_no_run_folder(zoo_home, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    crash_at(monkeypatch, 2)
    with pytest.raises(Crash):
        fit(recipe)
    assert not RunFolder.of(recipe).path.exists()


def test_a_damaged_last_checkpoint_is_not_resumed(zoo_home, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    _fit_crashing_at(recipe, 6, monkeypatch)
    run = RunFolder.of(recipe)
    run.last_checkpoint.write_bytes(run.last_checkpoint.read_bytes()[:100])  # truncated save
    assert run.resume_point() is None
    messages: list[str] = []
    assert fit(recipe, echo=messages.append).metrics["resumed_from_step"] is None
    assert any("starting" in m for m in messages)


def test_same_recipe_and_seed_give_identical_metrics_json(zoo_home, tmp_path, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*RESUMABLE, "trainer.max_steps=6"])
    first = json.loads(fit(recipe).run.metrics_file.read_text())
    monkeypatch.setenv("ZOO_HOME", str(tmp_path / "again"))
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "again-cache"))  # the data made again too
    second = json.loads(fit(recipe).run.metrics_file.read_text())
    for record in (first, second):
        record.pop("wall_time_s")
        record.pop("checkpoint")  # the path, under each ZOO_HOME
    assert first == second
    assert first["seeds"]["data"] == 0 and first["seeds"]["init"] == 0
    other = load_recipe("recipes/vae_occupancy.yaml", [*RESUMABLE, "trainer.max_steps=6", "seed=1"])
    assert fit(other).metrics["metrics"] != first["metrics"]


def _nan_after(monkeypatch: pytest.MonkeyPatch, step: int) -> None:
    original = VAETask.training_step

    def nan_loss(self, batch, batch_idx):
        loss = original(self, batch, batch_idx)
        return loss * float("nan") if self.trainer.global_step >= step else loss

    monkeypatch.setattr(VAETask, "training_step", nan_loss)


def test_a_nan_loss_stops_naming_the_step_and_the_last_good_checkpoint(zoo_home, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    _nan_after(monkeypatch, 9)
    with pytest.raises(ZooError) as err:
        fit(recipe)
    message = str(err.value)
    run = RunFolder.of(recipe)
    assert "training loss is nan at step 9" in message
    assert str(run.last_checkpoint) in message and "nonfinite_loss: skip" in message
    assert torch.load(run.last_checkpoint, weights_only=True)["global_step"] == 8


def test_nonfinite_loss_skip_leaves_the_batches_out(zoo_home, monkeypatch):
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*RESUMABLE, "nonfinite_loss=skip"])
    _nan_after(monkeypatch, 20)
    result = fit(recipe)
    weights = _weights(result.run)
    assert all(torch.isfinite(w).all() for w in weights.values() if w.is_floating_point())
    assert result.metrics["skipped_batches"] > 0


def test_an_unwritable_home_fails_in_one_line_before_training(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("ZOO_HOME", str(blocker / "home"))
    code = main(["fit", "recipes/vae_occupancy.yaml", *RESUMABLE])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err[-1].startswith("zoo: error: cannot write the run folder")
    assert "ZOO_HOME" in err[-1] and not any("Traceback" in line for line in err)


def test_a_full_disk_fails_in_one_line_before_training(zoo_home, monkeypatch, capsys):
    import shutil

    from zoo import runs

    full = shutil.disk_usage(zoo_home.parent)._replace(free=10 * 2**20)
    monkeypatch.setattr(runs.shutil, "disk_usage", lambda path: full)
    code = main(["fit", "recipes/vae_occupancy.yaml", *RESUMABLE])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err[-1].startswith("zoo: error: only 10 MiB free")
    recipe = load_recipe("recipes/vae_occupancy.yaml", RESUMABLE)
    assert not RunFolder.of(recipe).path.exists()


@pytest.mark.slow
def test_sigkill_mid_epoch_then_resume_gives_the_uninterrupted_metrics(tmp_path):
    """A real `zoo fit` process killed with SIGKILL after its first resumable checkpoint."""
    overrides = [o for o in RESUMABLE if not o.startswith("trainer.max_steps")]
    overrides += ["trainer.max_steps=120", "checkpoint_every=10"]
    env = {**os.environ, "ZOO_HOME": str(tmp_path / "killed"), "ZOO_CACHE": str(tmp_path / "c")}
    command = [ZOO, "fit", "recipes/vae_occupancy.yaml", *overrides]
    run = kill_after_first_checkpoint(command, env, tmp_path / "killed" / "runs" / "vae_occupancy")
    assert not (run / "metrics.json").exists()
    assert run.with_name(f"{run.name}.lock").exists()  # left by the killed process
    killed_at = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"]
    assert 10 <= killed_at < 120 and killed_at % 9 != 0  # mid-epoch: 9 steps an epoch
    resumed = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resuming the unfinished run" in resumed.stderr
    assert not run.with_name(f"{run.name}.lock").exists()  # taken over, then released
    straight_env = {**env, "ZOO_HOME": str(tmp_path / "straight")}
    straight = subprocess.run(command, cwd=REPO, env=straight_env, capture_output=True, text=True)
    assert straight.returncode == 0, straight.stderr[-2000:]
    a = json.loads((run / "metrics.json").read_text())
    b = json.loads(next((tmp_path / "straight" / "runs").glob("*/*/metrics.json")).read_text())
    assert a["resumed_from_step"] == killed_at and a["steps"] == b["steps"] == 120
    assert a["metrics"] == b["metrics"]


def test_a_sweep_resumes_its_interrupted_point_from_its_checkpoint(zoo_home, tmp_path, monkeypatch):
    from zoo.sweep import load_sweep, run_sweep

    last = dict(o.split("=", 1) for o in RESUMABLE)  # later overrides win, as on a command line
    settings = "\n".join(f"  {k}: {v}" for k, v in last.items())
    path = tmp_path / "two_seeds.yaml"
    path.write_text(
        f"recipe: {REPO / 'recipes/vae_occupancy.yaml'}\nset:\n{settings}\ngrid: {{seed: [0, 1]}}\n"
    )
    fitted: list[int] = []
    original = zoo.callbacks.StepSeed.on_train_batch_start

    def crash_second_point(self, trainer, pl_module, batch, batch_idx):
        if trainer.global_step == 0 and batch_idx == 0:
            fitted.append(self.seed)
        if self.seed == 1 and trainer.global_step == 13:
            raise Crash("pre-empted")
        original(self, trainer, pl_module, batch, batch_idx)

    with monkeypatch.context() as m:
        m.setattr(zoo.callbacks.StepSeed, "on_train_batch_start", crash_second_point)
        first = run_sweep(load_sweep(path))
    assert [p.status for p in first.points] == ["finished", "failed"] and fitted == [0, 1]
    messages: list[str] = []
    again = run_sweep(load_sweep(path), echo=messages.append)
    assert [p.status for p in again.points] == ["finished", "finished"]
    assert any("finished before" in m for m in messages)
    assert any("resuming the unfinished run" in m for m in messages)
    metrics = json.loads((Path(again.points[1].run) / "metrics.json").read_text())
    assert metrics["resumed_from_step"] == 12


def test_a_run_held_by_a_live_process_is_refused_and_a_dead_ones_lock_taken_over(zoo_home):
    import socket

    from zoo.run_lock import RunLockedError

    recipe = load_recipe("recipes/vae_occupancy.yaml", [*RESUMABLE, "trainer.max_steps=2"])
    lock = RunFolder.of(recipe).lock_file
    lock.parent.mkdir(parents=True)
    lock.write_text(json.dumps({"host": "another-node", "pid": 4242}))
    with pytest.raises(RunLockedError, match="being trained by process 4242 on another-node"):
        fit(recipe)
    dead = _dead_pid()
    lock.write_text(json.dumps({"host": socket.gethostname(), "pid": dead}))
    assert fit(recipe).trained and not lock.exists()


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_a_save_cut_short_leaves_the_previous_checkpoint_whole(tmp_path, monkeypatch):
    from zoo.callbacks import AtomicCheckpointIO

    io = AtomicCheckpointIO()
    path = tmp_path / "last.ckpt"
    io.save_checkpoint({"global_step": 1, "w": torch.ones(3)}, path)

    def killed_midway(obj, f):
        f.write(b"PK\x03\x04 half a zip")
        raise Crash("killed during the save")

    monkeypatch.setattr(zoo.callbacks.torch, "save", killed_midway)
    with pytest.raises(Crash):
        io.save_checkpoint({"global_step": 2, "w": torch.zeros(3)}, path)
    assert torch.load(path, weights_only=True)["global_step"] == 1
    assert [p.name for p in tmp_path.iterdir()] != ["last.ckpt"]  # the partial file is apart
    assert all(p.name.startswith(".last.ckpt.tmp-") for p in tmp_path.iterdir() if p != path)


def test_a_run_resumed_after_a_validation_tests_the_best_weights_of_the_whole_fit(
    zoo_home, tmp_path, monkeypatch
):
    """``last.ckpt`` at step 9 is saved at the step's end, before step 9's validation writes
    ``best.ckpt``: the resumed fit must still know that best, overwrite it in place when it
    does better, and test what an uninterrupted fit tests (not step 9's weights)."""
    validating = [
        *RESUMABLE,
        "trainer.max_steps=27",
        "trainer.check_val_every_n_epoch=1",
        "checkpoint_every=9",
    ]
    recipe = load_recipe("recipes/vae_occupancy.yaml", validating)
    straight = fit(recipe)
    monkeypatch.setenv("ZOO_HOME", str(tmp_path / "second-home"))
    _fit_crashing_at(recipe, 13, monkeypatch)  # after step 9's validation and checkpoint
    run = RunFolder.of(recipe)
    stopped = torch.load(run.last_checkpoint, map_location="cpu", weights_only=False)
    assert stopped["global_step"] == 9 and run.best_checkpoint.is_file()
    resumed = fit(recipe)
    assert sorted(p.name for p in run.checkpoint_dir.iterdir()) == ["best.ckpt", "last.ckpt"]
    assert resumed.metrics["metrics"] == straight.metrics["metrics"]
    for key, value in _weights(straight.run).items():
        assert torch.equal(value, _weights(resumed.run)[key]), key


def test_a_resumed_fit_takes_its_best_from_the_files_each_with_the_score_it_earned(tmp_path):
    """The state in ``last.ckpt`` may name an older best than ``best.ckpt`` holds, or (a run an
    older zoo resumed) a ``best-v1.ckpt`` beside it: the better recorded score wins, and
    ``settle`` moves a winning ``best-v1.ckpt`` onto ``best.ckpt``, which evaluation reads."""
    from lightning.pytorch.callbacks import ModelCheckpoint

    from zoo.callbacks import BestCheckpoint

    best = BestCheckpoint(tmp_path, "val/iou", "max")
    # Lightning hands a callback the state saved under its key: an older run's is this one's
    older = ModelCheckpoint(dirpath=tmp_path, filename="best", monitor="val/iou", mode="max")
    assert best.state_key == older.state_key

    def write(name: str, score: float) -> str:
        record = {"callbacks": {best.state_key: {"best_model_score": torch.tensor(score)}}}
        torch.save(record, tmp_path / name)
        return str(tmp_path / name)

    def restore(tracked: str, score: float) -> None:
        s = torch.tensor(score)
        best.load_state_dict(
            {"dirpath": best.dirpath, "best_model_score": s, "best_model_path": tracked,
             "best_k_models": {tracked: s}, "kth_best_model_path": tracked, "kth_value": s}
        )  # fmt: skip

    # last.ckpt predates the validation that wrote best.ckpt: its state names an older score
    restore(write("best.ckpt", 0.7), 0.5)
    assert best.best_model_path == str(tmp_path / "best.ckpt")
    assert float(best.best_model_score) == pytest.approx(0.7)
    # an older zoo's best-v1.ckpt, worse than best.ckpt: best.ckpt stays the best
    restore(write("best-v1.ckpt", 0.6), 0.6)
    assert best.best_model_path == str(tmp_path / "best.ckpt")
    # better than best.ckpt: it is the best, and settle() moves it onto best.ckpt
    restore(write("best-v1.ckpt", 0.8), 0.8)
    assert best.best_model_path == str(tmp_path / "best-v1.ckpt")
    best.settle()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best.ckpt"]
    assert float(best.recorded_score(tmp_path / "best.ckpt")) == pytest.approx(0.8)
    assert best.best_model_path == str(tmp_path / "best.ckpt")
    assert best.best_k_models == {str(tmp_path / "best.ckpt"): best.best_model_score}
