"""Seconds a shape of ``zoo touches``: both policies' touches of one shape, each estimate scored.

Loads a flow checkpoint conditioned on touches (``zoo fit recipes/cond_fm_touches.yaml``), then
times :meth:`TouchExperiment.run` on the first ``--shapes`` shapes of ``--split`` (loading the
checkpoint and preparing the data are left out: they are paid once a run). With ``--against
REF`` the same experiment also runs from a git worktree of ``REF`` (say, the commit before a
change), alternating with this tree ``--repeat`` times, so that the table shows the change's
ratio side by side, measured in the same run on the same machine.

    python benchmarks/touches.py $ZOO_HOME/runs/cond_fm_touches/<hash>/checkpoints/best.ckpt
    python benchmarks/touches.py CKPT --against 2c3baee --shapes 5 --repeat 2
    python benchmarks/touches.py CKPT --against 107354b --dense --shapes 10 --repeat 3

``--dense`` adds this tree with every voxel of the scored grids decoded (``zoo touches
--dense``), which tells the coarse-to-fine decode's share of a change from the rest.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from worktree import REPO, worktree

#: run in a fresh interpreter, its PYTHONPATH naming the tree measured
TIMED = """
import json, sys, time
from pathlib import Path
from zoo.checkpoint import load, recipe_datamodule
from zoo.systems.shape_from_grasp.touch_experiment import TouchExperiment, TouchSettings
checkpoint, split, shapes = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
dense = {"dense": True} if sys.argv[4] == "dense" else {}
task = load(checkpoint, {})
data = recipe_datamodule(task)
data.setup()
start = time.perf_counter()
experiment = TouchExperiment(task, data, TouchSettings(shapes=shapes, splits=(split,), **dense))
experiment.run(progress=False)
print(json.dumps({"seconds": time.perf_counter() - start}))
"""


def timed(tree: Path, checkpoint: Path, split: str, shapes: int, dense: bool = False) -> float:
    """Seconds of the experiment on ``shapes`` shapes, run by the zoo of ``tree`` (``dense``:
    with ``TouchSettings.dense``, every voxel of the scored grids decoded)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "WANDB_MODE": "offline"}
    out = subprocess.run(
        [sys.executable, "-c", TIMED, str(checkpoint), split, str(shapes), "dense" * dense],
        env=env, capture_output=True, text=True, cwd=tree,
    )  # fmt: skip
    if out.returncode != 0:
        raise SystemExit(f"the experiment failed in {tree}:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])["seconds"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a cond_fm_touches checkpoint")
    parser.add_argument("--split", default="test")
    parser.add_argument("--shapes", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--against", help="a git ref to measure beside this tree")
    parser.add_argument(
        "--dense", action="store_true", help="also time this tree decoding dense grids (--dense)"
    )
    args = parser.parse_args()
    with contextlib.ExitStack() as stack:
        trees = {"this tree": (REPO, False)}
        if args.dense:
            trees["this tree, --dense"] = (REPO, True)
        if args.against:
            trees[args.against] = (stack.enter_context(worktree(args.against)), False)
        seconds: dict[str, list[float]] = {name: [] for name in trees}
        for _ in range(args.repeat):
            for name, (tree, dense) in trees.items():  # alternating: all see the same load
                seconds[name].append(timed(tree, args.checkpoint, args.split, args.shapes, dense))
    print(f"zoo touches, {args.shapes} shapes of {args.split}, {args.repeat} repeat(s)\n")
    print("| tree | s / shape (median) | runs |")
    print("|---|---|---|")
    for name, values in seconds.items():
        per_shape = statistics.median(values) / args.shapes
        runs = ", ".join(f"{v / args.shapes:.2f}" for v in values)
        print(f"| {name} | {per_shape:.2f} | {runs} |")
    if args.against:
        ratio = statistics.median(seconds[args.against]) / statistics.median(seconds["this tree"])
        print(f"\n{args.against} / this tree: {ratio:.2f}x")


if __name__ == "__main__":
    main()
