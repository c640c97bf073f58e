"""The main job's stages, before and after issue 37, measured side by side in one run.

The main job's wall time on a shared 2-core machine swings with the machine's load, so this
script times what each stage is made of, the old and the new settings alternating round by
round so that neither gets a quieter machine, on the finished runs of the main job in
``--home`` (``zoo fit recipes/cond_fm_contacts.yaml`` there first):

- **fit**: the time each finished run recorded (its training is the same code and settings
  before and after, so it is not timed again);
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

import torch

import zoo.models.vae as vae_module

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
    fits = {stage: recorded_fit(checkpoints[stage]) for stage, _name, _ in STAGES}
    lines = [
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average "
        f"{os.getloadavg()[0]:.2f}; evaluation: median of {args.rounds} rounds, the flow "
        f"stages' timed on {args.shapes} and {2 * args.shapes} shapes a split and extrapolated "
        f"to all {sum(SHAPES.values())}; fit: the time the "
        "finished run recorded (the same code and settings before and after)",
        "",
        "| stage | fit before s | fit after s | evaluation before s | evaluation after s | "
        "evaluation ratio |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    totals = {"before": 0.0, "after": 0.0}
    for stage, _name, _ in STAGES:
        before = statistics.median(evals[(stage, "before")])
        after = statistics.median(evals[(stage, "after")])
        totals["before"] += fits[stage] + before
        totals["after"] += fits[stage] + after
        lines.append(
            f"| {stage} | {fits[stage]:.0f} | {fits[stage]:.0f} | {before:.0f} | {after:.0f} | "
            f"{after / before:.2f} |"
        )
    ratio = totals["after"] / totals["before"]
    lines.append(
        f"| total | | | {totals['before']:.0f} (with fits) | {totals['after']:.0f} (with fits) "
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
