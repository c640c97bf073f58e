"""Shared fixtures: every test gets its own ZOO_HOME; prepared datasets are shared per session."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

# Tiny tensors: one intra-op thread spares a pool's overhead (the fast suite ran 9.6 minutes
# instead of 10.2 on 2 cores), here and in the `zoo` processes the tests start. Set before
# torch loads; a value in the environment wins.
os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]

# Overrides that make any recipe on the built-in grasp data run in seconds.
TINY_DATA = [
    "data.n_shapes=8",
    "data.n_heldout=2",
    "data.grid_resolution=8",
    "data.n_surface_samples=64",
    "data.grasps_per_shape=2",
    "data.eval_grasps_per_shape=3",
    "data.free_points=8",
    "data.batch_size=4",
]
TINY_TRAIN = [
    "trainer.max_steps=3",
    "trainer.check_val_every_n_epoch=1",
    "trainer.val_check_interval=1.0",  # once an epoch, where a recipe validates by steps
    "trainer.enable_progress_bar=false",
    "trainer.enable_model_summary=false",
    "trainer.accelerator=cpu",
    "logger=none",
]
TINY = TINY_DATA + TINY_TRAIN
# The same for the voxel data (voxel LDM): 16^3 grids, 8 shapes of three training families.
TINY_VOXELS = [
    "data.n_shapes=9",
    "data.n_heldout=2",
    "data.val_fraction=0.34",
    "data.resolution=16",
    "data.batch_size=4",
]
# The same for the robot video (world model): 6 + 2 episodes of 12 steps.
TINY_ROBOT_VIDEO = [
    "data.n_episodes=6",
    "data.n_heldout=2",
    "data.val_fraction=0.34",
    "data.steps=12",
    "data.batch_size=4",
]
# A LeRobot recipe also needs a dataset: the test writes one (tests/lerobot_files.py) and
# points data.root at it.
TINY_LEROBOT = ["data.batch_size=4", "data.val_fraction=0.25", "task.action_dim=4"]
# The same for the surfaces (vision to touch): 10 + 4 materials of 16x16 pixels at three angles.
TINY_SURFACES = [
    "data.n_materials=10",
    "data.n_heldout=4",
    "data.val_fraction=0.3",
    "data.image_size=16",
    "data.view_angles=[-45,-40,-10]",
    "data.batch_size=4",
]
# The same for the grasp views (the pre-grasp paper's pre-grasps): the voxel data's 9 shapes, 3
# extra, 8 candidates a 32 x 32 view.
TINY_GRASP_VIEWS = [
    "data.n_shapes=9",
    "data.n_heldout=2",
    "data.val_fraction=0.34",
    "data.n_extra=3",
    "data.n_test=2",
    "data.candidates=8",
    "data.view_points=96",
    "data.view_resolution=32",
    "data.batch_size=8",
]
# ACRONYM's layout: a recipe on it also needs files, which the test writes
# (tests/acronym_files.py) and points data.files and data.mesh_root at.
TINY_ACRONYM = ["data.candidates=4", "data.view_points=64", "data.view_resolution=24",
                "data.batch_size=4", "data.val_fraction=0.34"]  # fmt: skip
TINY_DATA_BY_NAME = {
    "grasps": TINY_DATA,
    "voxels": TINY_VOXELS,
    "robot_video": TINY_ROBOT_VIDEO,
    "lerobot": TINY_LEROBOT,
    "surfaces": TINY_SURFACES,
    "grasp_views": TINY_GRASP_VIEWS,
    "acronym": TINY_ACRONYM,
}
# Task settings of a tiny stage beyond the data's, by task name.
TINY_TASK = {
    "voxel_vae": ["task.vae.resolution=16", "task.vae.channels=[8,16,16]"],
    "voxel_ldm": ["task.eval_points=64", "task.sample_steps=2", "task.denoiser.channels=8"],
    "voxel_classifier": ["task.channels=[8,8]"],
    "frame_denoiser": ["task.batch_size=4"],
    "code_features": ["task.encoder.channels=[8,8]", "task.encoder.features=8"],
    "tactile_regression": ["task.channels=[8,8]"],
    "vt_clusters": ["task.channels=[4,4]", "task.hidden=8"],
    "gasf_gan": [
        "task.generator.channels=[4,8]",
        "task.critic.channels=4",
        "task.critic.layers=1",
        "task.n_critic=2",
    ],
    "grasp_net": [
        "task.points=32",
        "task.evaluator.point_channels=[8,16]",
        "task.evaluator.head_channels=[8]",
        "task.generated_shapes=3",
        "task.generation_steps=2",
        "task.generation_batch=2",
    ],
    "world_model": [
        "task.denoiser.channels=8",
        "task.conditioner.hidden=16",
        "task.sample_steps=2",
        "task.horizon=3",
        "task.eval_rollouts=2",
        "task.statistics_windows=16",
    ],
}

# Denoiser settings of a tiny stage, by denoiser name, where the task's above do not apply.
TINY_DENOISER = {
    "resnet_unet": ["task.denoiser.decoder_channels=[8,8,8,8,8]"],
}
# A tiny cascade: two stages (the second trains on the first's predictions), a few windows.
TINY_CASCADE = ["cascade.stages=2", "task.cascade_windows=16"]

# Task settings that switch a stage's pictures off, by task name.
NO_PICTURES = {
    "vae": "task.pictures=false",
    "latent_flow": "task.pictures=0",
    "voxel_vae": "task.pictures=false",
    "voxel_ldm": "task.pictures=false",
    "world_model": "task.pictures=false",
    "tactile_regression": "task.pictures=0",
    "gasf_gan": "task.pictures=0",
    "grasp_net": "task.pictures=0",
}


def tiny(recipe_path: str | Path, pictures: bool = True) -> list[str]:
    """TINY for a recipe and every stage it requires: trainer settings belong to each stage,
    the data overrides follow the recipe's links to the stage that owns the data. Without
    ``pictures``, no stage draws any (they take seconds, and tests of their own)."""
    from zoo.recipe import load_recipe

    top = load_recipe(recipe_path)
    overrides = [*TINY_DATA_BY_NAME[top.cfg["data"]["name"]], *TINY_TRAIN]
    seen: set[str] = set()

    def stage_overrides(recipe) -> list[str]:
        extra = [] if pictures else [NO_PICTURES.get(recipe.task_name, "")]
        extra += TINY_TASK.get(recipe.task_name, [])
        denoiser = (recipe.cfg["task"].get("denoiser") or {}).get("name")
        if denoiser in TINY_DENOISER:  # another architecture's sizes than the task's default
            extra = [e for e in extra if not e.startswith("task.denoiser.")]
            extra += TINY_DENOISER[denoiser]
        return [*TINY_TRAIN, *(e for e in extra if e)]

    def walk(recipe, prefix: str) -> None:
        for stage, sub in recipe.requires.items():
            if stage in seen or (stage == "previous" and "cascade" in recipe.cfg):
                continue  # stages are shared by name; a cascade's stages take the top's
            seen.add(stage)
            overrides.extend(f"{prefix}requires.{stage}.{o}" for o in stage_overrides(sub))
            data = sub.cfg["data"]["name"]
            if data != top.cfg["data"]["name"] and not sub.requires:
                # a stage that owns other data than the top's (the grasp model's voxel LDM)
                overrides.extend(f"{prefix}requires.{stage}.{o}" for o in TINY_DATA_BY_NAME[data])
            walk(sub, f"{prefix}requires.{stage}.")

    overrides += stage_overrides(top)[len(TINY_TRAIN) :]
    if "cascade" in top.cfg:
        overrides += TINY_CASCADE
    walk(top, "")
    return overrides


# The installed console script of the interpreter running the tests (a venv need not be active).
ZOO = str(Path(sys.executable).with_name("zoo"))


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("zoo-cache")


@pytest.fixture(autouse=True)
def zoo_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, shared_cache: Path) -> Path:
    home = tmp_path / "zoo-home"
    monkeypatch.setenv("ZOO_HOME", str(home))
    monkeypatch.setenv("ZOO_CACHE", str(shared_cache))
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    monkeypatch.chdir(REPO)
    return home


# What Lightning's DDP launcher writes into os.environ (even for one process): left behind by an
# in-process evaluation, a later `zoo` subprocess would inherit them and take itself for a rank
# launched from outside (LOCAL_RANK: it spawns no peer and waits) on a port still held
# (MASTER_PORT: EADDRINUSE).
DISTRIBUTED_ENV = ("MASTER_ADDR", "MASTER_PORT", "NODE_RANK", "LOCAL_RANK", "WORLD_SIZE", "RANK")


@pytest.fixture(autouse=True)
def no_leaked_process_group():
    """Each test ends with the process group it made destroyed and Lightning's variables gone."""
    before = {k: os.environ.get(k) for k in DISTRIBUTED_ENV}
    yield
    import torch.distributed as dist

    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()
    for key, value in before.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture(scope="module")
def module_home(tmp_path_factory) -> Path:
    """One ZOO_HOME for a test module (through :func:`shared`): stages its tests all require,
    such as the tiny voxel VAE and classifier, are fitted once."""
    return tmp_path_factory.mktemp("module-home")


@pytest.fixture
def shared(module_home: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """This test runs in its module's ZOO_HOME instead of its own."""
    monkeypatch.setenv("ZOO_HOME", str(module_home))
    return module_home


def zoo_in_process(*args: str) -> subprocess.CompletedProcess:
    """``zoo *args`` called in this process (``zoo.cli.main``, as the console script calls it)
    with its output captured: the exit code and the lines the command prints, without the 7 s a
    new Python spends importing torch and Lightning here. ZOO_HOME is the test's (the
    ``zoo_home`` fixture sets it). Use :func:`run_zoo` where the test needs a process of its
    own (a kill, a traceback, what a fresh interpreter imports)."""
    import contextlib
    import io

    from zoo.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return subprocess.CompletedProcess(["zoo", *args], code, out.getvalue(), err.getvalue())


def zoo_at(home: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``zoo *args`` with ZOO_HOME ``home``: in this process (:func:`zoo_in_process`) when
    ``home`` is the test's own (the ``zoo_home`` fixture's), else in a subprocess
    (:func:`run_zoo`). For tests of what a command prints and returns, not of a process."""
    if os.environ.get("ZOO_HOME") == str(home):
        return zoo_in_process(*args)
    return run_zoo(home, *args, timeout=timeout)


def run_zoo(home: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``zoo *args`` in a subprocess from the repository, with ZOO_HOME ``home``."""
    return subprocess.run(
        [ZOO, *args], cwd=REPO, env=zoo_env(home), capture_output=True, text=True, timeout=timeout
    )


def zoo_env(home: Path) -> dict[str, str]:
    """The environment for a `zoo` subprocess that uses this test's ZOO_HOME."""
    return {**os.environ, "ZOO_HOME": str(home)}


def free_port() -> int:
    """A free TCP port for a process group's rendezvous (``MASTER_PORT``), drawn below Linux's
    ephemeral range (32768-60999): a port the kernel hands out for ``bind(0)`` or an outgoing
    connection can be taken again between the check and the rendezvous (EADDRINUSE in CI)."""
    for _ in range(100):
        port = random.randint(20000, 32000)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError("no free port in 20000-32000")


def make_distribution(site: Path, name: str, entry_points: str, code: str | None) -> None:
    """An installed distribution ``name`` 0.1.0 in the folder ``site`` (put it on ``sys.path``)
    with ``entry_points`` in the ``zoo.plugins`` group and, unless ``code`` is ``None``, a
    package ``name`` holding ``code``."""
    if code is not None:
        (site / name).mkdir(parents=True)
        (site / name / "__init__.py").write_text(code)
    info = site / f"{name}-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(f"[zoo.plugins]\n{entry_points}\n")


class Crash(Exception):
    """What :func:`crash_at` raises."""


def crash_at(monkeypatch: pytest.MonkeyPatch, step: int) -> None:
    """Make training raise :class:`Crash` before the batch of step ``step``, like a process that
    dies there."""
    import zoo.callbacks

    original = zoo.callbacks.StepSeed.on_train_batch_start

    def crashing(self, trainer, pl_module, batch, batch_idx):
        if trainer.global_step == step:
            raise Crash(f"crash at step {step}")
        original(self, trainer, pl_module, batch, batch_idx)

    monkeypatch.setattr(zoo.callbacks.StepSeed, "on_train_batch_start", crashing)


def kill_after_first_checkpoint(command: list[str], env: dict[str, str], run_root: Path) -> Path:
    """Start ``command`` (a `zoo fit`), SIGKILL it as soon as a run folder under ``run_root``
    holds ``checkpoints/last.ckpt``, and return that run folder."""
    proc = subprocess.Popen(command, cwd=REPO, env=env, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not list(run_root.glob("*/checkpoints/last.ckpt")):
        assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint appeared"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    (run,) = (p for p in run_root.iterdir() if p.is_dir())
    return run
