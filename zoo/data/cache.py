"""The one cache under every datamodule: content-addressed, checksummed, atomic folders of arrays,
and the process pool that fills them.

A cache entry is a folder ``<root>/<key>/``, ``key`` the hash of what determines its content
(the data node, less loader settings), holding ``.npz`` files of plain arrays (read without
pickle) and ``meta.json``. ``meta.json``'s ``files`` holds each file's size and sha256 and
``format`` the layout's version; a datamodule adds what it needs (counts, settings, ...).

- **Atomic.** An entry is written into ``<key>.tmp-<host>-<pid>`` and renamed when complete
  (:meth:`CacheFolder.writing`), so a killed preparation never leaves an entry that looks
  whole; the next one removes the temporary folders of this host's dead processes.
- **Checksummed.** :meth:`CacheFolder.verify` checks every file against ``meta.json`` (hashed in
  1 MiB chunks: about half a second for the main job's 260 MiB); a mismatch, a missing or
  truncated file, an unreadable ``meta.json`` or another format raises :class:`BrokenCacheError`,
  on which :meth:`CacheFolder.load` discards the entry with a warning and prepares it again.
- **Parallel.** :func:`parallel_map` spreads the work over spawned processes; each job draws
  its random numbers from its own seed, so the result does not depend on the number of workers.

This module imports neither torch nor Lightning, so the pool's processes start light.
"""

from __future__ import annotations

import glob
import hashlib
import json
import multiprocessing
import os
import shutil
import warnings
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from zoo.errors import ZooError
from zoo.processes import environment_restored, process_alive, this_host

META = "meta.json"
_CHUNK = 1 << 20  # bytes hashed at a time
_TMP = ".tmp-"  # <key>.tmp-<host>-<pid>: an entry being written (or killed while it was)
#: fewer jobs run in this process: a spawned pool costs seconds to start
POOL_MIN_JOBS = 64

T = TypeVar("T")


class BrokenCacheError(ZooError):
    """A cache folder that does not match its ``meta.json``: prepare it again.

    Attributes:
        folder: the cache folder.
        reason: what is wrong, in a few words.
    """

    def __init__(self, folder: Path, reason: str) -> None:
        super().__init__(f"prepared dataset {folder} is broken ({reason}); delete it to rebuild")
        self.folder = folder
        self.reason = reason

    def __reduce__(self) -> tuple[type, tuple[Path, str]]:
        return type(self), (self.folder, self.reason)


def file_digest(path: Path) -> str:
    """The sha256 of a file, as hex, read in 1 MiB chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def folder_fingerprint(root: Path) -> list[tuple[str, int, int]]:
    """``(path, size, mtime in ns)`` of every file under ``root``, sorted: part of the cache key
    of data read from a user's folder, so that an edited file is prepared again."""
    root = Path(root)
    return sorted(
        (str(p.relative_to(root)), p.stat().st_size, p.stat().st_mtime_ns)
        for p in root.rglob("*")
        if p.is_file()
    )


def file_record(path: Path) -> dict[str, Any]:
    """What ``meta.json``'s ``files`` holds of one file: ``{"bytes": ..., "sha256": ...}``."""
    return {"bytes": path.stat().st_size, "sha256": file_digest(path)}


def write_synced(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and flush it to the disk."""
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


class CacheWriter:
    """Fills the temporary folder of an entry being written (see :meth:`CacheFolder.writing`).

    Attributes:
        folder: the temporary folder.
        meta: what ``meta.json`` gets besides ``files`` and ``format``; set it before the
            ``with`` block ends.
        files: the :func:`file_record` of every file written, by name.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.meta: dict[str, Any] = {}
        self.files: dict[str, dict[str, Any]] = {}

    def write_arrays(self, name: str, arrays: Mapping[str, np.ndarray]) -> None:
        """Write ``arrays`` as the ``.npz`` file ``name``, flushed to the disk, and record it."""
        path = self.folder / name
        with open(path, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        self.files[name] = file_record(path)


class CacheFolder:
    """One cache entry: a folder of ``.npz`` files and their ``meta.json``.

    Args:
        folder: ``<root>/<key>``.
        format_version: the layout's version; an entry of another version is broken.
    """

    def __init__(self, folder: Path, format_version: int) -> None:
        self.folder = Path(folder)
        self.format_version = format_version

    @property
    def complete(self) -> bool:
        """Whether a writer finished the entry (it may still fail :meth:`verify`)."""
        return (self.folder / META).exists()

    @contextmanager
    def writing(self) -> Iterator[CacheWriter]:
        """Write the entry atomically: the ``with`` block fills a :class:`CacheWriter`'s
        temporary folder, which gets its ``meta.json`` and is renamed to :attr:`folder` when the
        block ends; an error inside it removes the folder. Another process that completed the
        same entry first wins, and this one's copy is dropped."""
        remove_dead_temp_folders(self.folder)
        tmp = self.folder.with_name(f"{self.folder.name}{_TMP}{this_host()}-{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        writer = CacheWriter(tmp)
        try:
            yield writer
            meta = {**writer.meta, "files": writer.files, "format": self.format_version}
            write_synced(tmp / META, json.dumps(meta, indent=2).encode())
            try:
                tmp.rename(self.folder)
            except OSError:  # another process finished the same entry first
                if not self.complete:
                    raise
                shutil.rmtree(tmp, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def read_meta(self) -> dict[str, Any]:
        """The entry's ``meta.json``, checked for its format and its ``files``.

        Raises:
            BrokenCacheError: missing or unparseable, of another format, or without ``files``.
        """
        try:
            meta = json.loads((self.folder / META).read_text())
        except (OSError, ValueError) as exc:
            raise BrokenCacheError(self.folder, f"{META} is unreadable: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("format") != self.format_version:
            found = meta.get("format") if isinstance(meta, dict) else None
            raise BrokenCacheError(
                self.folder,
                f"{META} has format {found}, this zoo reads format {self.format_version}",
            )
        if not isinstance(meta.get("files"), dict):
            raise BrokenCacheError(self.folder, f"{META} has no object of files")
        return meta

    def verify(self, meta: Mapping[str, Any]) -> None:
        """Check every file of ``meta["files"]``: present, same size, same sha256.

        Raises:
            BrokenCacheError: naming the first file that does not match.
        """
        for name, expected in meta["files"].items():
            if not isinstance(expected, dict) or not {"bytes", "sha256"} <= expected.keys():
                raise BrokenCacheError(self.folder, f"{META} has no checksum of {name}")
            path = self.folder / name
            if not path.is_file():
                raise BrokenCacheError(self.folder, f"{name} is missing")
            size = path.stat().st_size
            if size != expected["bytes"]:
                raise BrokenCacheError(
                    self.folder, f"{name} has {size} bytes, expected {expected['bytes']}"
                )
            if file_digest(path) != expected["sha256"]:
                raise BrokenCacheError(self.folder, f"{name} does not match its sha256")

    def read_arrays(self, name: str) -> dict[str, np.ndarray]:
        """The arrays of the ``.npz`` file ``name``, read without pickle.

        Raises:
            BrokenCacheError: the file cannot be read.
        """
        try:
            with np.load(self.folder / name, allow_pickle=False) as npz:
                return {k: npz[k] for k in npz.files}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise BrokenCacheError(self.folder, f"{name} is unreadable: {exc}") from exc

    def discard(self) -> None:
        """Delete the entry: renamed aside first, so that no reader ever sees it half deleted;
        an entry already gone (another process discarded it) is fine."""
        aside = self.folder.with_name(f"{self.folder.name}.broken-{this_host()}-{os.getpid()}")
        try:
            self.folder.rename(aside)
        except FileNotFoundError:
            return
        shutil.rmtree(aside, ignore_errors=True)

    def prepare(self, fill: Callable[[CacheWriter], None]) -> bool:
        """Write the entry with ``fill`` unless it is complete; returns whether it wrote it.

        A folder without ``meta.json`` (not written by a writer) is discarded with a warning.
        """
        if self.complete:
            return False
        if self.folder.exists():
            warn_rebuild(self.folder, f"it has no {META}")
            self.discard()
        with self.writing() as writer:
            fill(writer)
        return True

    def load(self, fill: Callable[[CacheWriter], None], read: Callable[[CacheFolder], T]) -> T:
        """``read(self)`` of the entry, prepared first with ``fill`` unless complete; an entry
        that ``read`` finds broken (:class:`BrokenCacheError`) is discarded with a warning,
        prepared again and read again."""
        self.prepare(fill)
        try:
            return read(self)
        except BrokenCacheError as exc:
            warn_rebuild(exc.folder, exc.reason)
            self.discard()
            self.prepare(fill)
            return read(self)


def remove_dead_temp_folders(target: Path) -> list[Path]:
    """Remove ``target``'s temporary folders left by killed writers on this host (their process
    is gone); those of other hosts (a shared cache disk) are left alone. Returns the folders
    removed."""
    removed = []
    for tmp in target.parent.glob(f"{glob.escape(target.name)}{_TMP}*"):
        owner, _, pid = tmp.name[len(target.name) + len(_TMP) :].rpartition("-")
        # a folder named <key>.tmp-<pid> (no host) was written by this host before hosts
        if not pid.isdigit() or process_alive(owner or this_host(), int(pid)):
            continue
        shutil.rmtree(tmp, ignore_errors=True)
        removed.append(tmp)
    return removed


def warn_rebuild(folder: Path, reason: str) -> None:
    """Warn that the cache entry ``folder`` is discarded and prepared again, and why."""
    warnings.warn(
        f"data: prepared dataset {folder} is broken ({reason}); deleting it and preparing the "
        "dataset again",
        stacklevel=3,
    )


def parallel_map(
    fn: Callable[[Any], T], jobs: Sequence[Any], workers: int, min_jobs: int = POOL_MIN_JOBS
) -> Iterator[T]:
    """``map(fn, jobs)`` in order, in ``workers`` spawned processes from ``min_jobs`` jobs on
    (``fn`` must be a module-level function); fewer jobs, or one worker, run here."""
    if workers <= 1 or len(jobs) < min_jobs:
        yield from map(fn, jobs)
        return
    context = multiprocessing.get_context("spawn")  # open3d and torch threads do not survive fork
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        with _single_threaded_children():  # map() starts the workers as it submits the jobs
            results = pool.map(fn, jobs, chunksize=max(1, min(16, len(jobs) // (8 * workers))))
        yield from results


#: what sets the thread pools of OpenMP (torch, open3d) and of numpy's BLAS in a new process
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _single_threaded_children() -> AbstractContextManager[None]:
    """Processes started inside run one thread each: the workers already share the cores, and
    threads of several workers contending for one core wait on each other (10% of a data
    preparation's time on two cores). The variables of this process are restored after."""
    return environment_restored((), **dict.fromkeys(_THREAD_VARIABLES, "1"))


def entry_identity(entry: CacheFolder, generator_version: int) -> dict[str, Any]:
    """What a run records of the cache entry it read, and checks before it is reused: the
    entry's name (the hash of what configures the data), its layout's version, the version of
    the code that made it, and a checksum of its ``meta.json`` (which holds every file's sha256;
    ``None`` while the entry is not prepared)."""
    meta = entry.folder / META
    checksum = hashlib.sha256(meta.read_bytes()).hexdigest()[:16] if meta.is_file() else None
    return {
        "entry": entry.folder.name,
        "format": entry.format_version,
        "generator": generator_version,
        "checksum": checksum,
    }


def identity_change(recorded: Mapping[str, Any], current: Mapping[str, Any]) -> str | None:
    """How the data a run read differs from the data its recipe reads now (``None``: the same).
    A checksum is compared only when both are known (the entry may not be prepared yet)."""
    for key, what in (("generator", "generator version"), ("format", "format version"),
                      ("entry", "cache entry")):  # fmt: skip
        if recorded.get(key) != current.get(key):
            return f"its data's {what} was {recorded.get(key)}, now {current.get(key)}"
    theirs, mine = recorded.get("checksum"), current.get("checksum")
    if theirs and mine and theirs != mine:
        return f"its data ({current.get('entry')}) was made again with other contents"
    return None
