"""``zoo show-data RECIPE``: a picture of shapes of a recipe's dataset with their grasps."""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.cli.prepare import recipe_datamodule_of
from zoo.cli.recipe_arguments import add_recipe_arguments
from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show-data", help="picture shapes of a recipe's dataset with their grasps")
    add_recipe_arguments(p)
    p.add_argument("--split", default="train", help="train, val or heldout")
    p.add_argument("--count", type=int, default=4, help="number of shapes")
    p.add_argument("--out", type=Path, default=Path("shapes.png"), help="PNG to write")


def run(args: argparse.Namespace) -> int:
    from zoo.systems.shape_from_grasp.grasp_figure import picture_split

    if args.count < 1:
        raise UsageError("--count must be at least 1")
    picture = picture_split(recipe_datamodule_of(args), args.split, args.count, args.out)
    print(f"picture: {picture}")
    return 0
