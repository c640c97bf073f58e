"""One trainer per run folder: a lock file that names the host and process that holds it.

Two ``zoo fit`` (or ``zoo sweep``) processes that share a ``ZOO_HOME`` (a cluster's shared
disk) never train the same run at once: the second is told who holds it and moves on. A lock
left by a process that was killed on this host is taken over, so a killed run resumes; one left
by another host is named in the error, for the user to remove once that job is gone.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import TracebackType

from zoo.errors import ZooError
from zoo.processes import process_alive, this_host


class RunLockedError(ZooError):
    """Another live process is training this run."""


class RunLock:
    """``with RunLock(folder / "running.lock"):`` holds the run for this process.

    Raises:
        RunLockedError: on entering, when another live process (or another host) holds it.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.owner = {"host": this_host(), "pid": os.getpid()}

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):  # a second try after removing a stale lock
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                holder = self._holder()
                if holder is not None and process_alive(holder.get("host"), int(holder["pid"])):
                    raise RunLockedError(
                        f"{self.path.parent} is being trained by process {holder['pid']} on "
                        f"{holder['host']}; wait for it, or remove {self.path} if that job is gone"
                    ) from None
                self.path.unlink(missing_ok=True)  # its process died: take the run over
                continue
            with os.fdopen(fd, "w") as f:
                json.dump(self.owner, f)
            return self
        raise RunLockedError(f"could not take {self.path}; another process keeps taking it")

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._holder() == self.owner:
            self.path.unlink(missing_ok=True)

    def _holder(self) -> dict | None:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None  # unreadable: half-written by a process that died while taking it
