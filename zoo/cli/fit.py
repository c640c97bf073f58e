"""``zoo fit RECIPE [OVERRIDES]``: fit a recipe and the stages it requires."""

from __future__ import annotations

import argparse

from zoo.cli.metrics_table import format_metrics
from zoo.cli.recipe_arguments import add_recipe_arguments, load_recipe_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help="fit a recipe (and the stages it requires)")
    add_recipe_arguments(p)
    p.add_argument("--fresh", action="store_true", help="train again even if a finished run exists")
    p.add_argument(
        "--refit",
        nargs="?",
        const=ALL,
        action="append",
        metavar="NAME",
        help="fit again every stage, the required ones included (--refit), or the stage NAME "
        "(its name under requires: or its recipe's name; repeat for several) and the stages "
        "that require it",
    )


#: ``--refit`` without a name: every stage
ALL = "*"


def run(args: argparse.Namespace) -> int:
    from zoo.runs import fit, is_primary_process

    names = args.refit or []
    refit = True if ALL in names else names
    result = fit(load_recipe_of(args), fresh=args.fresh, refit=refit)
    if is_primary_process():  # the other processes of a multi-process run say nothing
        print(format_metrics(result.metrics))
    return 0
