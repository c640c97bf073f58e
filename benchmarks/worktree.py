"""A git worktree of another revision, for the benchmarks that time this tree beside it
(``--against REF``): ``PYTHONPATH`` naming the folder runs that revision's zoo."""

from __future__ import annotations

import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@contextmanager
def worktree(ref: str) -> Iterator[Path]:
    """A detached worktree of ``ref`` in a temporary folder, removed on leaving."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "against"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(folder), ref],
            check=True, capture_output=True,
        )  # fmt: skip
        try:
            yield folder
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(folder)],
                check=False, capture_output=True,
            )  # fmt: skip
