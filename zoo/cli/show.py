"""``zoo show RECIPE [OVERRIDES]``: the resolved recipe, its run folder and its hashes."""

from __future__ import annotations

import argparse

from zoo.cli.recipe_arguments import add_recipe_arguments, load_recipe_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="print the resolved recipe and its hashes")
    add_recipe_arguments(p)


def run(args: argparse.Namespace) -> int:
    from zoo.runs import RunFolder, compose

    recipe = load_recipe_of(args)
    comp = compose(recipe)
    print(recipe.to_yaml(), end="")
    print(f"# run:  {RunFolder.of(recipe).path}")
    print(f"# hash: {recipe.hash}")
    cache = getattr(comp.datamodule, "cache_dir", None)
    if cache is not None:
        print(f"# data: {cache}")
    for stage, sub in recipe.requires.items():
        print(f"# requires.{stage}: {sub.name} {sub.hash}")
    return 0
