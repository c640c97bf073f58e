"""``zoo compare SOURCES``: paper-style tables and plots of runs, sweeps or a wandb group."""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="tables and plots of runs, sweeps or a wandb group")
    p.add_argument("sources", nargs="*", help="run folders, sweep files or sweep names")
    p.add_argument("--group", help="add the runs of this wandb group (offline runs included)")
    p.add_argument("--split", action="append", help="only this split (repeatable)")
    p.add_argument(
        "--metric",
        action="append",
        help="only the metrics matching this pattern, e.g. 'mean_*' (repeatable)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("comparison"), help="path stem of the .md/.csv/.png"
    )


def run(args: argparse.Namespace) -> int:
    from zoo.compare import compare

    if not args.sources and not args.group:
        raise UsageError("give run folders, sweeps or --group NAME to compare")
    words = [*map(str, args.sources), *(["--group", args.group] if args.group else [])]
    words += [w for split in args.split or [] for w in ("--split", split)]
    words += [w for metric in args.metric or [] for w in ("--metric", repr(metric))]
    command = " ".join(["zoo compare", *words, "--out", str(args.out)])
    tables, paths = compare(args.sources, args.out, args.group, args.split, command, args.metric)
    for table in tables:
        print(table.markdown() + "\n")
    for path in paths:
        print(f"wrote {path}")
    return 0
