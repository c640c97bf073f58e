"""Start-up time of the commands that only read: ``zoo --help``, ``zoo list``, ``zoo runs``.

Each command runs as a fresh process, ``--repeat`` times; the best and the median wall time are
reported beside two references measured in the same run: the interpreter alone (``python -c
pass``, the floor) and ``python -c "import torch"`` (what any command that imports torch pays).
With ``--against REF`` the same commands also run from a git worktree of ``REF`` (say, the
commit before a change), so the table shows the change's ratio side by side.

``zoo runs`` lists a ``ZOO_HOME`` holding three finished runs (recipe.yaml and metrics.json,
no checkpoints), made in a temporary folder.

    python benchmarks/cli_startup.py
    python benchmarks/cli_startup.py --against HEAD~1 --repeat 5
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from worktree import worktree

COMMANDS = {"zoo --help": ["--help"], "zoo list": ["list"], "zoo runs": ["runs"]}
RUN_CLI = "import sys; from zoo.cli import main; sys.exit(main(sys.argv[1:]))"


def timed(argv: list[str], env: dict[str, str], repeat: int) -> list[float]:
    """Wall seconds of ``repeat`` runs of ``argv`` (each must exit 0), started in ``ZOO_HOME``
    (a folder without a ``zoo`` package, so ``PYTHONPATH`` decides which zoo runs)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=env["ZOO_HOME"])
        times.append(time.perf_counter() - start)
        if out.returncode != 0:
            raise SystemExit(f"{' '.join(argv)} failed: {out.stderr.strip()[-500:]}")
    return times


def fake_home(root: Path) -> Path:
    """A ZOO_HOME with three finished runs."""
    for i, name in enumerate(["vae_occupancy", "cond_fm_contacts_warm", "cond_fm_contacts"]):
        run = root / "runs" / name / f"{i:012d}"
        run.mkdir(parents=True)
        (run / "recipe.yaml").write_text(f"name: {name}\n")
        metrics = {"val/iou": 0.5 + i / 10, "val/loss": 0.3, "heldout/iou": 0.4, "steps": 100}
        (run / "metrics.json").write_text(json.dumps({"metrics": metrics}))
    return root


def row(label: str, times: list[float], reference: float | None = None) -> str:
    best, median = min(times), statistics.median(times)
    ratio = f"{reference / best:8.1f}x" if reference else " " * 9
    return f"{label:<34} {best:8.3f} {median:8.3f} {ratio}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each command")
    parser.add_argument("--against", metavar="REF", help="also time the commands at this revision")
    args = parser.parse_args()
    python = sys.executable
    script = str(Path(python).with_name("zoo"))
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        env = {**os.environ, "ZOO_HOME": str(fake_home(Path(tmp) / "home"))}
        env.pop("PYTHONPATH", None)
        old_env = None
        if args.against:
            old_env = {**env, "PYTHONPATH": str(stack.enter_context(worktree(args.against)))}
        print(f"{'command':<34} {'best s':>8} {'median s':>8} {'speed-up':>9}")
        print(row("python -c pass", timed([python, "-c", "pass"], env, args.repeat)))
        torch = timed([python, "-c", "import torch"], env, args.repeat)
        print(row("python -c 'import torch'", torch))
        for label, argv in COMMANDS.items():
            before = None
            if old_env is not None:
                old_times = timed([python, "-c", RUN_CLI, *argv], old_env, args.repeat)
                before = min(old_times)
                print(row(f"{label} at {args.against}", old_times))
            now = timed([python, "-c", RUN_CLI, *argv], env, args.repeat)
            print(row(f"{label} (this tree)", now, before))
            print(row(f"{label} (console script)", timed([script, *argv], env, args.repeat)))


if __name__ == "__main__":
    main()
