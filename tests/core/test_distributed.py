"""Two processes on the CPU (DDP over gloo): training runs, and the synchronised test metrics
equal a single-process evaluation of the same checkpoint on the same data."""

from __future__ import annotations

import json
import math
import subprocess

import pytest
from conftest import REPO, ZOO, free_port, zoo_env

from zoo.runs import evaluate_checkpoint

# 27 val+train shapes: 3 val, 3 test and 3 ood_test shapes (5 held out, halved), so each split
# shards unevenly (2 + 1).
DDP = [
    "data.n_shapes=27",
    "data.n_heldout=5",
    "data.grid_resolution=8",
    "data.n_surface_samples=64",
    "data.grasps_per_shape=2",
    "data.batch_size=2",
    "trainer.max_steps=60",
    "trainer.check_val_every_n_epoch=100",
    "trainer.val_check_interval=1.0",  # the recipe validates by steps
    "trainer.enable_progress_bar=false",
    "trainer.enable_model_summary=false",
    "trainer.accelerator=cpu",
    "trainer.devices=2",
    "trainer.strategy=ddp",
    "task.lr=0.01",
    # 60 steps: the settings under which so short a run learns something (val IoU > 0)
    "task.lr_schedule=constant",
    "task.warmup_steps=0",
    "task.kl_weight=1e-3",
    "task.vae.latent_every_layer=false",
    "task.pictures=false",
    "logger=none",
]


@pytest.mark.slow
def test_ddp_metrics_equal_single_process_metrics(zoo_home, monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    done = subprocess.run(
        [ZOO, "fit", "recipes/vae_occupancy.yaml", *DDP],
        cwd=REPO,
        env={**zoo_env(zoo_home), "OMP_NUM_THREADS": "1", "MASTER_PORT": str(free_port())},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (metrics_file,) = (zoo_home / "runs" / "vae_occupancy").glob("*/metrics.json")
    ddp = json.loads(metrics_file.read_text())
    assert ddp["processes"] == 2 and ddp["steps"] == 60
    assert done.stdout.count("ood_test/iou ") == 1  # only rank 0 prints
    single = evaluate_checkpoint(ddp["checkpoint"], trainer_settings={"devices": 1})
    assert single["processes"] == 1
    assert set(single["metrics"]) == set(ddp["metrics"])
    assert single["metrics"]["test/iou"] > 0  # a trained model, not a trivial zero
    for key, value in single["metrics"].items():
        assert math.isclose(ddp["metrics"][key], value, rel_tol=1e-6, abs_tol=1e-9), key
