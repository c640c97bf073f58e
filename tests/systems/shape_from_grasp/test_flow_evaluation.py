"""The flow stage's evaluation: metric states on the task's device, the same metrics under 2
processes as under 1 (a split smaller than the process count included), and a resumed flow stage
with a VAE conditioner ending as an uninterrupted one."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from conftest import REPO, TINY_DATA, ZOO, kill_after_first_checkpoint, tiny
from torchmetrics import Metric

from zoo.recipe import load_recipe
from zoo.runs import compose, fit

RECIPE = "recipes/cond_fm_contacts_warm.yaml"


def metric_states(module: torch.nn.Module) -> list[tuple[str, torch.Tensor]]:
    """Every tensor of every torchmetrics state under ``module`` (list states item by item)."""
    out = []
    for name, metric in module.named_modules():
        if isinstance(metric, Metric):
            for state in metric._defaults:
                value = getattr(metric, state)
                out += [
                    (f"{name}.{state}", v) for v in (value if isinstance(value, list) else [value])
                ]
    return out


def test_every_metric_state_moves_with_the_task():
    recipe = load_recipe(RECIPE, [*tiny(RECIPE, pictures=False), "task.baselines=true"])
    task = compose(recipe).task
    task.build_metric_rows(["val", "heldout"])
    rows = task.eval_rows()
    assert rows == ["flow_warm", "vae_recon", "random_latent", "nearest_shape"]
    g = torch.Generator().manual_seed(0)
    task.metric_row("val", "flow_warm").update(
        torch.rand(2, 8, 8, 8, generator=g),
        torch.rand(2, 8, 8, 8, generator=g) > 0.5,
        torch.rand(2, 16, 3, generator=g) - 0.5,
        torch.randn(2, 32, generator=g),
        torch.randn(2, 32, generator=g),
        surface_seeds=[0, 1],
    )
    task.to("meta")
    states = metric_states(task)
    # 7 metrics a row on each split, the validation IoU and loss; list states hold the update
    assert sum(1 for n, _ in states if n.startswith("rows.")) >= 2 * len(rows) * 7
    assert any(n.startswith("rows.val.flow_warm.generative") for n, _ in states)
    assert {n.split(".")[0] for n, _ in states} >= {"rows", "val_iou", "_val_loss"}
    off = [n for n, t in states if t.device.type != "meta"]
    assert not off, f"metric states left behind by .to(): {off[:5]}"


# -- two processes --------------------------------------------------------------------------------

# 3 test shapes (2 + 1 over two processes) and 1 ood_test shape (1 + 0: a process with none)
SMALL_SPLITS = [
    *(o for o in TINY_DATA if not o.startswith("data.n_heldout")),
    "data.n_shapes=24",
    "data.n_heldout=1",
    "data.val_fraction=0.125",
]
VALIDATE = """
import json, sys
import lightning as L
from zoo.checkpoint import load
from zoo.recipe import Recipe
from zoo.runs import stage_datamodule
from zoo.checkpoint import read_checkpoint

checkpoint, devices, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
task = load(checkpoint)
recipe = Recipe.from_yaml(read_checkpoint(checkpoint)["zoo"]["recipe"])
trainer = L.Trainer(devices=devices, strategy="ddp" if devices > 1 else "auto", accelerator="cpu",
                    logger=False, enable_checkpointing=False, enable_progress_bar=False,
                    enable_model_summary=False)
(metrics,) = trainer.validate(task, datamodule=stage_datamodule(recipe, task), verbose=False)
if trainer.is_global_zero:
    json.dump({k: float(v) for k, v in metrics.items()}, open(out, "w"))
"""


def _run(command: list[str], home: Path) -> None:
    env = {**os.environ, "ZOO_HOME": str(home), "OMP_NUM_THREADS": "1"}
    done = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.mark.slow
def test_two_processes_evaluate_a_flow_checkpoint_as_one_does(zoo_home, tmp_path):
    overrides = [
        *tiny(RECIPE, pictures=False),
        *SMALL_SPLITS,
        *(f"requires.vae.{o}" for o in ("trainer.max_steps=30", "task.lr=0.01")),
        "trainer.max_steps=20",
        "task.iou_shapes=2",  # validation decodes val shapes 0 and 1, whichever process has them
        "task.baselines=true",  # the retrieval row, on both splits
    ]
    checkpoint = fit(load_recipe(RECIPE, overrides)).run.best_checkpoint
    results = {}
    for devices in (1, 2):
        settings = [f"trainer.devices={devices}", "trainer.accelerator=cpu"]
        settings += ["trainer.strategy=ddp"] if devices > 1 else []
        out = tmp_path / f"eval-{devices}.json"
        _run([ZOO, "eval", str(checkpoint), *settings, "--json", str(out)], zoo_home)
        script = tmp_path / "validate.py"
        script.write_text(VALIDATE)
        val = tmp_path / f"val-{devices}.json"
        _run([sys.executable, str(script), str(checkpoint), str(devices), str(val)], zoo_home)
        results[devices] = {**json.loads(out.read_text())["metrics"], **json.loads(val.read_text())}
    one, two = results[1], results[2]
    assert set(one) == set(two)
    assert {
        "ood_test/flow_warm/iou",
        "ood_test/nearest_shape/chamfer",
        "val/iou",
        "val/loss",
    } <= set(one)
    # real values on both splits (the bug read 0 where a process saw no shape)
    assert one["test/nearest_shape/iou"] > 0 and one["ood_test/nearest_shape/iou"] > 0, one
    for key, value in one.items():
        if value is None or math.isnan(value):  # undefined (too few shapes), null in JSON
            assert two[key] is None or math.isnan(two[key]), key
        else:
            # to 1e-6, relative or absolute: a process's batches hold other items than one
            # process's, and float32 matrix products of other batch sizes differ in the last
            # bits, which MMD², a difference of sums, lifts to about 1e-7 absolute
            assert math.isclose(two[key], value, rel_tol=1e-6, abs_tol=1e-6), (key, value, two[key])


# -- resume ---------------------------------------------------------------------------------------


@pytest.mark.slow  # issue 37: the fast suite's budget; its command has fast tests
def test_a_killed_flow_stage_with_a_vae_conditioner_resumes_to_the_uninterrupted_metrics(
    zoo_home, tmp_path, monkeypatch
):
    """A real `zoo fit` of the flow stage killed with SIGKILL after a periodic checkpoint, then
    resumed, ends with the metrics of a run never killed: the conditioning latents of the
    resumed run are those of the uninterrupted one."""
    overrides = [
        *tiny(RECIPE, pictures=False),
        "data.n_shapes=40",  # 36 training shapes, 4 a batch: 9 steps an epoch
        "trainer.max_steps=30",
        "trainer.check_val_every_n_epoch=100",
        "trainer.val_check_interval=1.0",  # the recipe validates by steps
        "checkpoint_every=4",
        "task.batch_size=4",
    ]
    fit(load_recipe(RECIPE, overrides).requires["vae"])  # both homes share the VAE stage
    straight_home = tmp_path / "straight"
    (straight_home / "runs").mkdir(parents=True)
    os.symlink(zoo_home / "runs" / "vae_occupancy", straight_home / "runs" / "vae_occupancy")
    command = [ZOO, "fit", RECIPE, *overrides]
    env = {**os.environ, "ZOO_HOME": str(zoo_home)}
    run = kill_after_first_checkpoint(command, env, zoo_home / "runs" / "cond_fm_contacts_warm")
    killed_at = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"]
    assert 4 <= killed_at < 30
    resumed = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resuming the unfinished run" in resumed.stderr
    monkeypatch.setenv("ZOO_HOME", str(straight_home))
    straight = fit(load_recipe(RECIPE, overrides))
    a = json.loads((run / "metrics.json").read_text())
    b = json.loads(straight.run.metrics_file.read_text())
    assert a["resumed_from_step"] == killed_at and a["steps"] == b["steps"] == 30
    assert a["metrics"] == b["metrics"]


def test_more_processes_than_shapes_to_evaluate_is_refused_before_anyone_waits(zoo_home):
    """Lightning skips the evaluation of a process with no item while the others wait for its
    metrics: a validation every process cannot take part in is refused, naming what to change."""
    from types import SimpleNamespace

    from zoo.errors import RecipeError

    data = compose(load_recipe(RECIPE, [*tiny(RECIPE), "data.val_fraction=0.125"])).datamodule
    data.prepare_data(progress=False)
    data.trainer = SimpleNamespace(global_rank=0, world_size=2)
    assert len(data.dataset("val")) == 1
    with pytest.raises(RecipeError, match="2 processes but the val split"):
        data.val_dataloader()
    data.trainer = SimpleNamespace(global_rank=0, world_size=1)
    assert len(data.val_dataloader()) == 1


@pytest.mark.parametrize("sigma", [0.05, 0.5])
def test_the_warm_source_is_centred_on_the_contacts_encoding_with_spread_warm_sigma(sigma):
    recipe = load_recipe(RECIPE, [*tiny(RECIPE, pictures=False), f"task.warm_sigma={sigma}"])
    task = compose(recipe).task
    torch.manual_seed(0)
    encoding = torch.randn(4, task.latent_shape[0])  # the contacts' VAE encoding, mu_c
    task.latent_std.fill_(2.0)
    task.latent_mean.fill_(0.5)
    task.conditioner.latent = lambda batch, rng=None: encoding  # what the VAE would give
    sources = torch.stack(
        [task.condition_and_source({"index": torch.arange(4)}, 4)[1] for _ in range(500)]
    )
    # in standardised latent units: the mean is the encoding's, the spread warm_sigma
    centre = (encoding - 0.5) / 2.0
    assert torch.allclose(sources.mean(0), centre, atol=5 * sigma / math.sqrt(500))
    assert sources.std(0).mean().item() == pytest.approx(sigma, rel=0.05)
