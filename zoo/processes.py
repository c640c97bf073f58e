"""Whether a process named by host and pid still runs: for lock files and temporary folders
that a killed process leaves behind on a disk that several hosts may share."""

from __future__ import annotations

import os
import socket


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
