"""The processes of a multi-process fit or evaluation: a child that dies stops the run in one
line, and Lightning's launcher leaves nothing behind in ``os.environ``.

Lightning's DDP launcher starts ranks ``1..N-1`` as copies of the command and then waits, in
the process group's rendezvous, for all of them. A child that dies before it joins leaves the
first process waiting until the rendezvous times out (30 minutes), or, when the child's status
is not 0, killed by Lightning without a word. :func:`watch_children` watches them from a thread:
a child that ends before the group is up, or with a failure at any time, stops the run within
a second, naming its rank and exit status.

The launcher also writes ``MASTER_ADDR``, ``MASTER_PORT``, ``LOCAL_RANK``, ... into the first
process's environment and never takes them back: a ``zoo`` process started later from the same
Python process would take itself for a launched rank. :func:`launcher_environment_restored`
puts them back as they were.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from zoo.processes import environment_restored

#: what Lightning's launcher writes into ``os.environ`` (even for one process)
LAUNCHER_VARIABLES = ("MASTER_ADDR", "MASTER_PORT", "NODE_RANK", "LOCAL_RANK", "WORLD_SIZE", "RANK")
#: the exit status of a run stopped because one of its processes died
CHILD_DIED_STATUS = 1
POLL_SECONDS = 0.5


@contextmanager
def launcher_environment_restored() -> Iterator[None]:
    """Restore :data:`LAUNCHER_VARIABLES` to what they were before the block."""
    with environment_restored(LAUNCHER_VARIABLES):
        yield


@contextmanager
def watch_children(trainer: Any) -> Iterator[None]:
    """While the block runs (``trainer.fit``, ``trainer.test``), stop the run in one line when a
    process that ``trainer``'s launcher started ends before the process group is up, or ends
    with a failure at any time (module docstring). A run of one process is not watched."""
    if getattr(trainer, "world_size", 1) <= 1:
        yield
        return
    stop = threading.Event()
    thread = threading.Thread(
        target=_watch, args=(trainer, stop), name="zoo-child-watch", daemon=True
    )
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=2)


def _watch(trainer: Any, stop: threading.Event) -> None:
    while not stop.wait(POLL_SECONDS):
        procs = getattr(getattr(trainer.strategy, "launcher", None), "procs", None) or []
        for local_rank, proc in enumerate(list(procs), start=1):
            status = proc.poll()
            if status is None or (status == 0 and _group_is_up()):
                continue
            _stop_the_run(trainer, procs, local_rank, proc.pid, status)


def _group_is_up() -> bool:
    import torch.distributed as dist

    return dist.is_available() and dist.is_initialized()


def _stop_the_run(trainer: Any, procs: list, local_rank: int, pid: int, status: int) -> None:
    """Say which process ended and how, end the others, and end this one (its main thread may
    be blocked inside the rendezvous, where no exception reaches it)."""
    rank = getattr(trainer, "node_rank", 0) * (len(procs) + 1) + local_rank
    when = "during the run" if _group_is_up() else "before the processes joined"
    how = f"was killed by signal {-status}" if status < 0 else f"exited with status {status}"
    print(
        f"zoo: error: the process of rank {rank} (pid {pid}) {how} {when}; stopping the run",
        file=sys.stderr,
        flush=True,
    )
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL if hasattr(signal, "SIGKILL") else signal.SIGTERM)
    os._exit(CHILD_DIED_STATUS)
