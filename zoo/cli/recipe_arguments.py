"""What the commands that take a recipe share: its arguments and loading it."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from zoo.recipe import Recipe


def add_recipe_arguments(p: argparse.ArgumentParser) -> None:
    """The recipe file and its dotted overrides, as positional arguments."""
    p.add_argument("recipe", help="recipe YAML file")
    p.add_argument("overrides", nargs="*", help="dotted overrides, e.g. task.vae.hidden=64")


def load_recipe_of(args: argparse.Namespace) -> Recipe:
    """The recipe that ``args`` names, composed with its overrides."""
    from zoo.recipe import load_recipe

    return load_recipe(args.recipe, args.overrides)
