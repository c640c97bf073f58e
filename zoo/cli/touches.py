"""``zoo touches CHECKPOINT``: shape estimates after 1 to T touches, the next one chosen by the
active or the random policy (:mod:`zoo.systems.shape_from_grasp.touch_experiment`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.cli.evaluate import evaluation_settings


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "touches",
        help="flow: IoU and Chamfer after 1..T touches chosen by the active and the random "
        "policy, beside retrieval from the same contacts (table, plot, JSON)",
    )
    p.add_argument("checkpoint", type=Path, help="a flow checkpoint conditioned on contacts")
    p.add_argument(
        "settings", nargs="*", help="evaluation settings of the model, e.g. task.refine_steps=20"
    )
    p.add_argument("--touches", type=int, default=5, help="touches of each shape")
    p.add_argument("--samples", type=int, default=24, help="active: samples behind p")
    p.add_argument("--shapes", type=int, help="the first N shapes of each split (default: all)")
    p.add_argument(
        "--split",
        action="append",
        help="test, ood_test, val, ... (repeatable; default: test and ood_test)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the first and the random touches")
    p.add_argument(
        "--oracle-shapes",
        type=int,
        default=0,
        help="the first N shapes of each split also run the oracle policy (every candidate "
        "executed on the true shape, the best IoU taken: a bound; default 0)",
    )
    p.add_argument("--out", type=Path, default=Path("touches"), help="folder for the files")


def run(args: argparse.Namespace) -> int:
    from zoo.systems.shape_from_grasp.touch_experiment import TouchSettings, run_touch_experiment

    touch_settings = TouchSettings(
        touches=args.touches, samples=args.samples, shapes=args.shapes,
        splits=tuple(args.split or TouchSettings.splits), seed=args.seed,
        oracle_shapes=args.oracle_shapes,
    )  # fmt: skip
    task_settings = evaluation_settings(args.settings, ("task",))["task"]
    words = [str(args.checkpoint), *args.settings, "--touches", str(args.touches)]
    words += ["--samples", str(args.samples), "--seed", str(args.seed)]
    words += ["--shapes", str(args.shapes)] * (args.shapes is not None)
    words += [w for split in args.split or [] for w in ("--split", split)]
    words += ["--oracle-shapes", str(args.oracle_shapes)] * (args.oracle_shapes > 0)
    command = " ".join(["zoo touches", *words, "--out", str(args.out)])
    paths = run_touch_experiment(args.checkpoint, task_settings, touch_settings, args.out, command)
    print(paths[2].read_text())
    for path in paths:
        print(f"wrote {path}")
    return 0
