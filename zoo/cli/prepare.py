"""``zoo prepare RECIPE``: prepare a recipe's dataset and picture a few of its items."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from zoo.cli.recipe_arguments import add_recipe_arguments, load_recipe_of
from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "prepare", help="prepare a recipe's dataset and picture a few shapes or episodes"
    )
    add_recipe_arguments(p)
    p.add_argument(
        "--picture", type=Path, help="PNG to write (default: in the dataset's cache folder)"
    )


def run(args: argparse.Namespace) -> int:
    datamodule = recipe_datamodule_of(args)
    if hasattr(datamodule, "write_preview"):  # voxel grids, robot video: their own picture
        folder = datamodule.prepare_data()
        counts = "; ".join(f"{k} {v}" for k, v in datamodule.describe().items())
        print(f"prepared {folder} ({counts})")
        print(f"picture: {datamodule.write_preview(args.picture or folder / 'preview.png')}")
        return 0
    from zoo.systems.shape_from_grasp.grasp_figure import picture_split
    from zoo.systems.shape_from_grasp.grasp_file import write_val_grasps

    folder = datamodule.prepare_data()
    datamodule.setup()
    counts = ", ".join(f"{k} {len(v)}" for k, v in datamodule.splits.items())
    print(f"prepared {folder} ({counts} shapes)")
    picture = picture_split(datamodule, "train", 4, args.picture or folder / "preview.png")
    print(f"picture: {picture}")
    grasps = write_val_grasps(datamodule, folder / "grasps")
    print(f"val grasps for `zoo sample --grasp`: {grasps}/val_0000.json ...")
    return 0


def recipe_datamodule_of(args: argparse.Namespace) -> Any:
    """The datamodule of the recipe ``args`` names; one with no shapes or preview is refused."""
    from zoo.runs import compose

    datamodule = compose(load_recipe_of(args)).datamodule
    if not hasattr(datamodule, "splits"):
        raise UsageError(f"{args.recipe}: its datamodule has no shapes to picture")
    return datamodule
