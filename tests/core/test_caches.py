"""The prepared dataset's cache: checksums, rebuilds of broken caches, killed preparations."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_DATA, ZOO

from zoo.recipe import load_recipe
from zoo.registry import DATAMODULES
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule
from zoo.systems.shape_from_grasp.grasp_data import BrokenCacheError, load_prepared

OVERRIDES = (*TINY_DATA, "data.seed=21", "data.prepare_workers=1")


def tiny_datamodule(*overrides: str) -> GraspDataModule:
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*OVERRIDES, *overrides])
    return DATAMODULES.build(recipe.cfg["data"], "data")


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> tuple[Path, dict[str, dict[str, np.ndarray]]]:
    """A prepared tiny dataset, prepared once, and its arrays by split."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ZOO_CACHE", str(tmp_path_factory.mktemp("pristine")))
        folder = tiny_datamodule().prepare_data(progress=False)
    splits, _ = load_prepared(folder)
    return folder, {name: split.arrays for name, split in splits.items()}


@pytest.fixture
def cached(tmp_path, monkeypatch, pristine) -> GraspDataModule:
    """A datamodule whose cache (this test's own) holds a copy of the pristine dataset."""
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    dm = tiny_datamodule()
    shutil.copytree(pristine[0], dm.cache_dir)
    return dm


def assert_same_arrays(dm: GraspDataModule, arrays: dict[str, dict[str, np.ndarray]]) -> None:
    assert set(dm.splits) == set(arrays)
    for split, expected in arrays.items():
        got = dm.splits[split].arrays
        assert set(got) == set(expected)
        for key, value in expected.items():
            assert np.array_equal(got[key], value), (split, key)


def test_meta_json_holds_the_size_and_sha256_of_every_split_file(pristine):
    folder, arrays = pristine
    files = json.loads((folder / "meta.json").read_text())["files"]
    assert set(files) == {f"{split}.npz" for split in arrays}
    for name, record in files.items():
        data = (folder / name).read_bytes()
        assert record == {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def flip_a_byte(folder: Path) -> str:
    path = folder / "train.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    return "train.npz does not match its sha256"


def truncate(folder: Path) -> str:
    path = folder / "val.npz"
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(size - 10)
    return f"val.npz has {size - 10} bytes, expected {size}"


def remove_a_file(folder: Path) -> str:
    (folder / "ood_test.npz").unlink()
    return "ood_test.npz is missing"


def garble_meta(folder: Path) -> str:
    (folder / "meta.json").write_text('{"counts": {"train"')
    return "meta.json is unreadable"


def make_it_old(folder: Path) -> str:
    """A cache as zoo wrote it before checksums: format 1, no "files"."""
    meta = json.loads((folder / "meta.json").read_text())
    del meta["files"]
    meta["format"] = 1
    (folder / "meta.json").write_text(json.dumps(meta))
    return "meta.json has format 1"


@pytest.mark.parametrize("damage", [flip_a_byte, truncate, remove_a_file, garble_meta, make_it_old])
def test_a_broken_cache_is_rebuilt_with_a_warning_and_identical_arrays(cached, pristine, damage):
    reason = damage(cached.cache_dir)
    with pytest.raises(BrokenCacheError, match=re.escape(reason)):
        load_prepared(cached.cache_dir)
    with pytest.warns(UserWarning, match=re.escape(f"{cached.cache_dir} is broken ({reason}")):
        cached.setup()
    assert_same_arrays(cached, pristine[1])
    load_prepared(cached.cache_dir)  # the rebuilt cache passes its own checks
    assert [p.name for p in cached.cache_dir.parent.iterdir()] == [cached.cache_dir.name]


def test_a_sound_cache_is_loaded_without_warning_or_rebuild(cached, pristine, recwarn):
    mtime = (cached.cache_dir / "train.npz").stat().st_mtime_ns
    cached.setup()
    assert not [w for w in recwarn if "broken" in str(w.message)]
    assert (cached.cache_dir / "train.npz").stat().st_mtime_ns == mtime
    assert_same_arrays(cached, pristine[1])


def test_a_cache_folder_without_meta_json_is_prepared_again(cached, pristine):
    (cached.cache_dir / "meta.json").unlink()
    with pytest.warns(UserWarning, match="it has no meta.json"):
        cached.setup()
    assert_same_arrays(cached, pristine[1])


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_preparing_removes_temp_folders_of_dead_processes_only(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    dm = tiny_datamodule()
    target, host = dm.cache_dir, socket.gethostname()
    dead = [f"{target.name}.tmp-{host}-{dead_pid()}", f"{target.name}.tmp-{dead_pid()}"]
    kept = [f"{target.name}.tmp-{host}-{os.getppid()}", f"{target.name}.tmp-elsewhere-{1}"]
    for name in dead + kept:
        (target.parent / name).mkdir(parents=True)
        (target.parent / name / "train.npz").write_bytes(b"half written")
    dm.prepare_data(progress=False)
    assert sorted(p.name for p in target.parent.iterdir()) == sorted([target.name, *kept])


def temp_folders(data: Path) -> list[Path]:
    return list(data.glob("*.tmp-*")) if data.exists() else []


def wait_for_temp_folder(proc: subprocess.Popen, data: Path, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while not temp_folders(data):
        assert proc.poll() is None, "zoo prepare ended before its temporary folder appeared"
        assert time.monotonic() < deadline, f"no temporary folder under {data} in {timeout} s"
        time.sleep(0.05)


@pytest.mark.slow
def test_a_killed_preparation_leaves_no_cache_and_the_next_one_rebuilds(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("ZOO_CACHE", str(cache))
    sized = ("data.n_shapes=120", "data.n_heldout=4")  # seconds of preparation
    proc = subprocess.Popen(
        [ZOO, "prepare", "recipes/vae_occupancy.yaml", *OVERRIDES, *sized],
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_for_temp_folder(proc, cache / "data")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    dm = tiny_datamodule(*sized)
    leftovers = temp_folders(cache / "data")
    assert [p.name.startswith(f"{dm.cache_dir.name}.tmp-") for p in leftovers] == [True]
    assert not dm.cache_dir.exists()
    assert not list((cache / "data").glob("*/meta.json"))  # nothing looks complete

    dm.setup()
    assert sorted(p.name for p in (cache / "data").iterdir()) == [dm.cache_dir.name]
    assert len(dm.splits["train"]) + len(dm.splits["val"]) == 120
    assert len(dm.splits["ood_val"]) == len(dm.splits["ood_test"]) == 2
    load_prepared(dm.cache_dir)


def test_the_cache_module_serves_any_datamodule(tmp_path):
    """What a new datamodule gets from zoo.data.cache: an atomic write, a checked read,
    and a broken entry rebuilt with a warning."""
    from zoo.data.cache import CacheFolder

    frames = {"frames": np.arange(24, dtype=np.uint8).reshape(2, 3, 4)}
    calls = []

    def fill(writer) -> None:
        calls.append(writer.folder)
        assert not (tmp_path / "abc").exists()  # nothing looks complete while it is written
        writer.write_arrays("train.npz", frames)
        writer.meta = {"count": 2}

    def read(cache: CacheFolder) -> dict[str, np.ndarray]:
        cache.verify(cache.read_meta())
        return cache.read_arrays("train.npz")

    cache = CacheFolder(tmp_path / "abc", format_version=1)
    got = cache.load(fill, read)
    assert np.array_equal(got["frames"], frames["frames"]) and len(calls) == 1
    assert calls[0].name.startswith("abc.tmp-") and not calls[0].exists()
    meta = cache.read_meta()
    assert meta["count"] == 2 and meta["format"] == 1 and set(meta["files"]) == {"train.npz"}
    assert np.array_equal(cache.load(fill, read)["frames"], frames["frames"]) and len(calls) == 1
    reason = flip_a_byte(cache.folder)
    with pytest.warns(UserWarning, match=re.escape(f"abc is broken ({reason}")):
        assert np.array_equal(cache.load(fill, read)["frames"], frames["frames"])
    assert len(calls) == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["abc"]
    with pytest.raises(BrokenCacheError, match="has format 1, this zoo reads format 2"):
        CacheFolder(cache.folder, format_version=2).read_meta()


def _thread_settings(_: int) -> tuple[str | None, str | None]:
    return os.environ.get("OMP_NUM_THREADS"), os.environ.get("OPENBLAS_NUM_THREADS")


def test_parallel_workers_run_one_thread_each_and_the_parent_keeps_its_settings(monkeypatch):
    from zoo.data.cache import parallel_map

    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    seen = set(parallel_map(_thread_settings, list(range(4)), workers=2, min_jobs=2))
    assert seen == {("1", "1")}
    assert os.environ["OMP_NUM_THREADS"] == "2" and "OPENBLAS_NUM_THREADS" not in os.environ
