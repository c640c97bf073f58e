"""``zoo runs``: the runs under ``$ZOO_HOME``, read without torch."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    sub.add_parser("runs", help="list runs under $ZOO_HOME")


def run(args: argparse.Namespace) -> int:
    from zoo.paths import runs_root
    from zoo.run_folder import list_runs

    runs = list_runs()
    if not runs:
        print(f"no runs under {runs_root()}")
        return 0
    for folder in runs:
        status = "finished" if folder.finished else "unfinished"
        summary = ""
        if folder.finished:
            m = folder.metrics()
            summary = "  ".join(f"{k} {v:.4f}" for k, v in list(m["metrics"].items())[:4])
        print(f"{folder.path.parent.name:<24} {folder.path.name}  {status:<10}  {summary}")
    return 0
