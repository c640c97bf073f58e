"""The main job's stages, before and after issue 37, measured side by side in one run.

The main job's wall time on a shared 2-core machine swings with the machine's load, so this
script times what each stage is made of, the old and the new settings alternating round by
round so that neither gets a quieter machine, on the finished runs of the main job in
``--home`` (``zoo fit recipes/cond_fm_contacts.yaml`` there first):

- **fit**: after, the time each finished run recorded; before, that plus its steps times the
  extra time a training batch took to fetch when the grasp dataset built it item by item and
  stacked them (its old ``__getitem__``, :func:`item_by_item`), the two fetches timed side by side
  (the steps' computation is the same code before and after);
- **evaluation**: ``zoo eval`` of each stage's checkpoint: the VAE's on every shape, the flow
  stages' on the first ``n`` and ``2 n`` shapes of each split (``--shapes``), extrapolated
  to every shape (200 val, 100 held-out) from the time a shape between the two. Before: grids decoded through the
  plain decoder path (``zoo.models.vae.IN_PLACE_DECODING = False``) and the warm-init stage
  evaluating the baselines beside its row; after: the in-place decoder and the warm-init stage
  evaluating its own row only (``recipes/cond_fm_contacts_warm.yaml``, ``baselines: false``).

The data's preparation (the same before and after) is not timed. Prints a table of seconds
and ratios (after / before) and writes it with ``--out``.

Usage: ``python benchmarks/main_job_cost.py --home ~/.zoo [--rounds 2] [--shapes 16]
[--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

import zoo.models.vae as vae_module
from zoo.checkpoint import read_checkpoint
from zoo.systems.shape_from_grasp.datamodule import _OPTIONAL_PER_GRASP as OPTIONAL_PER_GRASP
from zoo.systems.shape_from_grasp.datamodule import _PER_GRASP as PER_GRASP

#: the main job's stages: (their name in the table, recipe name, the evaluation setting that
#: differs before and after)
STAGES = (
    ("vae", "vae_occupancy", {}),
    ("warm", "cond_fm_contacts_warm", {"baselines": (True, False)}),
    ("model", "cond_fm_contacts", {}),
)
#: shapes evaluated a split in the main job
SHAPES = {"val": 200, "heldout": 100}


def finished_run(home: Path, name: str) -> Path:
    runs = sorted((home / "runs" / name).glob("*/metrics.json"), key=lambda f: f.stat().st_mtime)
    if not runs:
        sys.exit(
            f"{home} holds no finished {name} run: zoo fit recipes/cond_fm_contacts.yaml first"
        )
    return runs[-1].parent / "checkpoints" / "best.ckpt"


def time_evaluation(checkpoint: Path, settings: dict, in_place: bool) -> float:
    from zoo.runs import evaluate_checkpoint

    vae_module.IN_PLACE_DECODING = in_place
    try:
        start = time.perf_counter()
        evaluate_checkpoint(checkpoint, settings)
        return time.perf_counter() - start
    finally:
        vae_module.IN_PLACE_DECODING = True


def extrapolated(checkpoint: Path, settings: dict, in_place: bool, n: int) -> float:
    """The evaluation's seconds on every shape, from timing it on the first ``n`` and ``2 n``
    shapes of each split: its fixed part (the splits' latents, the retrieval index) once, and
    the time a shape times the shapes left."""
    counts = [sum(min(k, size) for size in SHAPES.values()) for k in (n, 2 * n)]
    t1, t2 = (
        time_evaluation(checkpoint, {**settings, "eval_shapes": k}, in_place) for k in (n, 2 * n)
    )
    per_shape = (t2 - t1) / (counts[1] - counts[0])
    return t1 + per_shape * (sum(SHAPES.values()) - counts[0])


def item_by_item(dataset, key):
    """The grasp dataset's item before issue 37 (its ``__getitem__``, batches then stacked by
    ``default_collate``): the baseline of the fetch."""
    epoch, i = key if isinstance(key, tuple) else (0, key)
    a = dataset.split.arrays
    g = dataset._grasp_of(epoch, i)
    item = {
        "points": torch.from_numpy(a["points"][i]),
        "occ": torch.from_numpy(a["occ"][i]),
        "index": torch.tensor(i),
        "grasp": torch.tensor(g),
        "family": torch.tensor(int(a["family"][i])),
        **{
            k: torch.from_numpy(np.ascontiguousarray(a[k][i, g]))
            for k in (*PER_GRASP, *OPTIONAL_PER_GRASP)
            if k in a
        },
    }
    if dataset.with_grid:
        item["grid"] = torch.from_numpy(dataset.split.grid(i))
        item["surface"] = torch.from_numpy(a["surface"][i])
    return item


def batch_seconds(checkpoint: Path, batched: bool, batches: int) -> float:
    """Seconds to fetch a training batch of the stage (its recipe's data and batch size):
    assembled at once (``__getitems__``, after) or item by item and stacked (before)."""
    from zoo.recipe import Recipe
    from zoo.runs import stage_datamodule
    from zoo.systems.shape_from_grasp.datamodule import ShapeGraspDataset

    recipe = Recipe.from_yaml(read_checkpoint(checkpoint)["zoo"]["recipe"])

    class Task:  # what stage_datamodule reads of a task
        batch_size = recipe.cfg["task"].get("batch_size")

    datamodule = stage_datamodule(recipe, Task())
    datamodule.setup("fit")
    saved = ShapeGraspDataset.__getitems__, ShapeGraspDataset.__getitem__
    if not batched:  # the DataLoader then fetches item by item, as before, and collates
        ShapeGraspDataset.__getitems__ = None
        ShapeGraspDataset.__getitem__ = item_by_item
    try:
        loader = iter(datamodule.train_dataloader())
        next(loader)
        start = time.perf_counter()
        for _ in range(batches):
            next(loader)
        return (time.perf_counter() - start) / batches
    finally:
        ShapeGraspDataset.__getitems__, ShapeGraspDataset.__getitem__ = saved


def recorded_fit(checkpoint: Path) -> float:
    """The fit's wall time that the finished run recorded (``metrics.json``)."""
    return float(
        json.loads((checkpoint.parents[1] / "metrics.json").read_text())["wall_time_s"]["fit"]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--home", type=Path, default=Path(os.environ.get("ZOO_HOME", "~/.zoo")))
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument(
        "--shapes",
        type=int,
        default=16,
        help="n: the flow stages are timed on n and 2n shapes a split",
    )
    parser.add_argument("--out", type=Path, help="write the table here (Markdown)")
    args = parser.parse_args()
    home = args.home.expanduser()
    os.environ["ZOO_HOME"] = str(home)  # the evaluations find the compared stages here
    checkpoints = {stage: finished_run(home, name) for stage, name, _ in STAGES}
    evals: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.rounds):
        for stage, _name, differs in STAGES:
            for version, in_place in (("before", False), ("after", True)):
                settings = {"pictures": 0, **{k: v[version == "after"] for k, v in differs.items()}}
                if stage == "vae":  # its evaluation has no subset: all of it
                    seconds = time_evaluation(checkpoints[stage], settings, in_place)
                else:
                    seconds = extrapolated(checkpoints[stage], settings, in_place, args.shapes)
                evals.setdefault((stage, version), []).append(seconds)
    fits = {}  # (before, after): the recorded fit, plus the steps' slower batches before
    for stage, _name, _ in STAGES:
        ckpt = checkpoints[stage]
        steps = json.loads((ckpt.parents[1] / "metrics.json").read_text())["steps"]
        item, batch = (
            statistics.median(batch_seconds(ckpt, batched, 5) for _ in range(args.rounds))
            for batched in (False, True)
        )
        after = recorded_fit(ckpt)
        fits[stage] = (after + steps * (item - batch), after)
    lines = [
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average "
        f"{os.getloadavg()[0]:.2f}; evaluation: median of {args.rounds} rounds, the flow "
        f"stages' timed on {args.shapes} and {2 * args.shapes} shapes a split and extrapolated "
        f"to all {sum(SHAPES.values())}; fit after: the time the finished run recorded; fit "
        "before: that plus its steps times the extra seconds a batch took to fetch item by item "
        "(timed side by side; the steps themselves are the same code)",
        "",
        "| stage | fit before s | fit after s | fit ratio | evaluation before s | "
        "evaluation after s | evaluation ratio |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    totals = {"before": 0.0, "after": 0.0}
    for stage, _name, _ in STAGES:
        before = statistics.median(evals[(stage, "before")])
        after = statistics.median(evals[(stage, "after")])
        fit_before, fit_after = fits[stage]
        totals["before"] += fit_before + before
        totals["after"] += fit_after + after
        lines.append(
            f"| {stage} | {fit_before:.0f} | {fit_after:.0f} | {fit_after / fit_before:.2f} | "
            f"{before:.0f} | {after:.0f} | {after / before:.2f} |"
        )
    ratio = totals["after"] / totals["before"]
    lines.append(
        f"| total, fit and evaluation | | | | {totals['before']:.0f} | {totals['after']:.0f} "
        f"| {ratio:.2f} |"
    )
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(
            f"`python benchmarks/main_job_cost.py --rounds {args.rounds} --shapes {args.shapes}`\n\n{text}\n"
        )


if __name__ == "__main__":
    main()
