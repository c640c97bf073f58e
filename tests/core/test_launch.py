"""Several processes: a rank that dies at start stops the run in one line instead of a hang,
and an in-process evaluation on two processes leaves Lightning's variables out of os.environ.

Each test starts real processes (a `zoo` or a Python script, and the rank Lightning launches
beside it): slow tests."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, TINY, ZOO, free_port, zoo_env

from zoo.launch import LAUNCHER_VARIABLES
from zoo.recipe import load_recipe
from zoo.runs import fit

TWO_PROCESSES = [
    *TINY, "task.pictures=0", "trainer.devices=2", "trainer.strategy=ddp", "logger=none",
]  # fmt: skip


def dying_rank(folder: Path, status: int) -> dict[str, str]:
    """An environment whose rank 1 ends with ``status`` as soon as its Python starts (a
    ``sitecustomize`` on its path), before it can join the others."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sitecustomize.py").write_text(
        f"import os\nif os.environ.get('LOCAL_RANK') == '1':\n    os._exit({status})\n"
    )
    return {"PYTHONPATH": str(folder), "MASTER_PORT": str(free_port())}


@pytest.mark.slow
@pytest.mark.parametrize("status", [3, 0])  # 0: the case Lightning never noticed, a hang
def test_a_rank_that_dies_at_start_stops_the_run_in_one_line(zoo_home, tmp_path, status):
    env = {**zoo_env(zoo_home), **dying_rank(tmp_path / "site", status)}
    started = time.monotonic()
    done = subprocess.run(
        [ZOO, "fit", "recipes/vae_occupancy.yaml", *TWO_PROCESSES],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    took = time.monotonic() - started
    assert done.returncode == 1, done.stderr[-2000:]
    line = (
        f"zoo: error: the process of rank 1 (pid {{}}) exited with status {status} before the "
        "processes joined; stopping the run"
    )
    (said,) = [x for x in done.stderr.splitlines() if x.startswith("zoo: error: the process")]
    pid = said.split("(pid ")[1].split(")")[0]
    assert said == line.format(pid)
    assert took < 60 + 30  # within 60 s of the death, beside the two interpreters' start


SCRIPT = """
import json, os, sys
from zoo.launch import LAUNCHER_VARIABLES
from zoo.recipe import load_recipe
from zoo.runs import fit
from zoo.runs import evaluate_checkpoint

launched = "LOCAL_RANK" in os.environ  # rank 1, started by Lightning's launcher
evaluate_checkpoint(sys.argv[1], trainer_settings={"devices": 2, "strategy": "ddp",
                                                   "accelerator": "cpu"})
if not launched:
    print("LEFT " + json.dumps({k: os.environ[k] for k in LAUNCHER_VARIABLES if k in os.environ}))
"""


@pytest.mark.slow
def test_an_in_process_evaluation_on_two_processes_leaves_no_launcher_variables(zoo_home, tmp_path):
    # 3 val and 3 held-out shapes: each process evaluates some of each
    recipe = load_recipe("recipes/vae_occupancy.yaml", [
        *TINY, "data.n_shapes=27", "data.n_heldout=3", "task.pictures=0", "logger=none",
    ])  # fmt: skip
    checkpoint = fit(recipe).run.best_checkpoint
    script = tmp_path / "evaluate.py"
    script.write_text(SCRIPT)
    # the launcher picks its own port; none of its variables may be left after the evaluation
    env = {k: v for k, v in zoo_env(zoo_home).items() if k not in LAUNCHER_VARIABLES}
    done = subprocess.run(
        [sys.executable, str(script), str(checkpoint)],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    (left,) = [x for x in done.stdout.splitlines() if x.startswith("LEFT ")]
    assert json.loads(left[len("LEFT ") :]) == {}
