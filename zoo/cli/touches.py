"""``zoo touches CKPT [CKPT ...]``: shape estimates after 1 to T touches, the next one chosen by
the active, the contact or the random policy (:mod:`zoo.systems.shape_from_grasp.touch_experiment`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.cli.evaluate import evaluation_settings
from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "touches",
        help="flow: IoU and Chamfer after 1..T touches chosen by the active, the contact and "
        "the random policy, beside retrieval from the same contacts (table, plot, JSON)",
    )
    p.add_argument(
        "checkpoints",
        nargs="*",
        metavar="CKPT",
        help="flow checkpoints conditioned on contacts (several: the seeds of one recipe, "
        "pooled), then any evaluation settings of the model, e.g. task.refine_steps=20",
    )
    p.add_argument("--touches", type=int, default=5, help="touches of each shape")
    p.add_argument("--samples", type=int, default=24, help="active and contact: samples behind p")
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
    p.add_argument(
        "--dense",
        action="store_true",
        help="decode every voxel of the scored grids (default: coarse grid refined near the "
        "surface, the same grids but for surface pieces thinner than 1/16 of the cube)",
    )
    p.add_argument(
        "--versus",
        type=Path,
        help="touches.json of another model's run with the same settings, on these shapes "
        "or more (a split's first shapes are paired; its seeds in the same order): each "
        "policy's estimate minus its, paired",
    )
    p.add_argument(
        "--record",
        type=Path,
        help="instead of checkpoints: an earlier run's touches.json, whose files are written "
        "again with --versus's differences added (nothing runs)",
    )
    p.add_argument(
        "--workers",
        type=int,
        help="processes running the checkpoints side by side (default: one a core, at most "
        "one a checkpoint); the record does not depend on it",
    )
    p.add_argument("--out", type=Path, default=Path("touches"), help="folder for the files")


def run(args: argparse.Namespace) -> int:
    from zoo.systems.shape_from_grasp.touch_experiment import (
        TouchSettings,
        add_versus,
        run_touch_experiment,
    )

    if args.record is not None:
        if args.checkpoints or args.versus is None:
            raise UsageError("--record takes no checkpoints, and needs --versus")
        command = f"zoo touches --record {args.record} --versus {args.versus} --out {args.out}"
        paths = add_versus(args.record, args.versus, args.out, command)
        return _printed(paths)
    touch_settings = TouchSettings(
        touches=args.touches, samples=args.samples, shapes=args.shapes,
        splits=tuple(args.split or TouchSettings.splits), seed=args.seed,
        oracle_shapes=args.oracle_shapes, dense=args.dense,
    )  # fmt: skip
    settings = [a for a in args.checkpoints if "=" in a]
    checkpoints = [Path(a) for a in args.checkpoints if "=" not in a]
    if not checkpoints:
        raise UsageError("zoo touches needs a flow checkpoint before its task.key=value settings")
    task_settings = evaluation_settings(settings, ("task",))["task"]
    words = [*map(str, checkpoints), *settings, "--touches", str(args.touches)]
    words += ["--samples", str(args.samples), "--seed", str(args.seed)]
    words += ["--shapes", str(args.shapes)] * (args.shapes is not None)
    words += [w for split in args.split or [] for w in ("--split", split)]
    words += ["--oracle-shapes", str(args.oracle_shapes)] * (args.oracle_shapes > 0)
    words += ["--dense"] * args.dense
    words += ["--versus", str(args.versus)] * (args.versus is not None)
    command = " ".join(["zoo touches", *words, "--out", str(args.out)])
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    paths = run_touch_experiment(
        checkpoints, task_settings, touch_settings, args.out, command, versus=args.versus,
        workers=args.workers,
    )  # fmt: skip
    return _printed(paths)


def _printed(paths: list[Path]) -> int:
    """Print the table (``paths[2]``) and every file written."""
    print(paths[2].read_text())
    for path in paths:
        print(f"wrote {path}")
    return 0
