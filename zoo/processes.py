"""What zoo asks of processes: whether one named by host and pid still runs (for lock files and
temporary folders that a killed process leaves behind on a disk that several hosts may share),
and environment variables set for a block and restored after it."""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator, Sequence
from contextlib import contextmanager


@contextmanager
def environment_restored(names: Sequence[str], **values: str) -> Iterator[None]:
    """Inside the block ``os.environ`` holds ``values``; after it, each of ``names`` (and of
    ``values``) is what it was before, unset where it was unset, whatever the block changed."""
    before = {name: os.environ.get(name) for name in (*names, *values)}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def this_host() -> str:
    """The name this host writes into lock files and temporary folder names."""
    return socket.gethostname()


def process_alive(host: str, pid: int) -> bool:
    """Whether process ``pid`` of ``host`` still runs, as far as this host can tell: a process
    of another host, or any process where ``os.kill(pid, 0)`` cannot probe (Windows, where it
    would end the process), counts as alive, so that nothing of a live job is taken or removed.
    """
    if host != this_host() or os.name == "nt":
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True
