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

from zoo.launch import LAUNCHER_VARIABLES  # noqa: E402  (imports no torch)

REPO = Path(__file__).resolve().parents[1]

# Trainer settings of a tiny stage: a few steps, validated once an epoch, nothing on the console.
TINY_TRAIN = [
    "trainer.max_steps=3",
    "trainer.check_val_every_n_epoch=1",
    "trainer.val_check_interval=1.0",  # once an epoch, where a recipe validates by steps
    "trainer.enable_progress_bar=false",
    "trainer.enable_model_summary=false",
    "trainer.accelerator=cpu",
    "logger=none",
]
# A tiny cascade: two stages (the second trains on the first's predictions), a few windows.
TINY_CASCADE = ["cascade.stages=2", "task.cascade_windows=16"]
#: a fit on the CPU that prints and logs nothing and draws no pictures
QUIET_FIT = [
    "trainer.enable_progress_bar=false",
    "trainer.enable_model_summary=false",
    "trainer.accelerator=cpu",
    "logger=none",
]


def data_tiny(name: str) -> list[str]:
    """The tiny settings that ``datamodule/<name>`` declares beside itself (its ``tiny``), as
    ``data.`` overrides."""
    from zoo.registry import DATAMODULES

    return [f"data.{item}" for item in getattr(DATAMODULES.get(name), "tiny", ())]


def task_tiny(name: str, pictures: bool = True, denoiser: str | None = None) -> list[str]:
    """The tiny settings that ``task/<name>`` declares beside itself, as ``task.`` overrides;
    without ``pictures``, ``pictures=0`` for a task that draws (its ``pictures`` setting); a
    ``denoiser`` that declares tiny settings of its own replaces the task's ``denoiser.`` ones."""
    import inspect

    from zoo.registry import DENOISERS, TASKS

    task = TASKS.get(name)
    off = not pictures and "pictures" in inspect.signature(task).parameters
    items = list(task.tiny) + (["pictures=0"] if off else [])
    own = getattr(DENOISERS.get(denoiser), "tiny", ()) if denoiser else ()
    if own:  # another architecture's sizes than the task's default
        items = [i for i in items if not i.startswith("denoiser.")]
        items += [f"denoiser.{i}" for i in own]
    return [f"task.{item}" for item in items]


# Overrides that make any recipe on the built-in grasp data run in seconds.
TINY_DATA = data_tiny("grasps")
TINY = TINY_DATA + TINY_TRAIN
# The same for the robot video: 6 + 2 episodes of 12 steps.
TINY_ROBOT_VIDEO = data_tiny("robot_video")


def tiny(recipe_path: str | Path, pictures: bool = True) -> list[str]:
    """The tiny settings of a recipe and of every stage it requires, from what each task,
    datamodule and denoiser declares beside itself (its ``tiny``): trainer settings belong to
    each stage, the data overrides follow the recipe's links to the stage that owns the data.
    Without ``pictures``, no stage draws any (they take seconds, and tests of their own)."""
    from zoo.recipe import load_recipe

    top = load_recipe(recipe_path)
    overrides = [*data_tiny(top.cfg["data"]["name"]), *TINY_TRAIN]
    seen: set[str] = set()

    def stage_overrides(recipe) -> list[str]:
        denoiser = (recipe.cfg["task"].get("denoiser") or {}).get("name")
        return [*TINY_TRAIN, *task_tiny(recipe.task_name, pictures, denoiser)]

    def walk(recipe, prefix: str) -> None:
        for stage, sub in recipe.requires.items():
            if stage in seen or (stage == "previous" and "cascade" in recipe.cfg):
                continue  # stages are shared by name; a cascade's stages take the top's
            seen.add(stage)
            overrides.extend(f"{prefix}requires.{stage}.{o}" for o in stage_overrides(sub))
            data = sub.cfg["data"]["name"]
            if data != top.cfg["data"]["name"] and not sub.requires:
                # a stage that owns other data than the top's (the grasp model's voxel LDM)
                overrides.extend(f"{prefix}requires.{stage}.{o}" for o in data_tiny(data))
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


# What Lightning's DDP launcher writes into os.environ (even for one process): zoo restores them
# (zoo.launch); the fixture below also covers a test that launches a Trainer of its own.
DISTRIBUTED_ENV = LAUNCHER_VARIABLES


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


def zoo_at(home: Path, *args: str) -> subprocess.CompletedProcess:
    """``zoo *args`` in this process (:func:`zoo_in_process`) with ZOO_HOME ``home`` for the
    call (a module's shared home, say): for tests of what a command prints, writes and returns,
    not of a process."""
    before = os.environ.get("ZOO_HOME")
    os.environ["ZOO_HOME"] = str(home)
    try:
        return zoo_in_process(*args)
    finally:
        if before is None:
            os.environ.pop("ZOO_HOME", None)
        else:
            os.environ["ZOO_HOME"] = before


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


def assert_same_metrics(actual: dict, expected: dict, system: str) -> None:
    """``actual`` holds ``expected``'s metrics, to float32 rounding: committed values were
    written on another CPU, whose kernels round in another order. The tiny vision-to-touch run
    keeps two digits: its properties are read back from GASF images through arccos, which
    magnifies rounding, and its R² and FID are differences of near-equal sums (R² about -300,
    FID about 3e-4). An undefined metric (``None``) stays undefined."""
    assert sorted(actual) == sorted(expected), "another set of metrics"
    rel = 2e-2 if system == "vision_to_touch" else 1e-4
    for key, value in expected.items():
        if value is None:
            assert actual[key] is None, key
        else:
            assert actual[key] == pytest.approx(value, rel=rel, abs=1e-6), f"{key} moved"
