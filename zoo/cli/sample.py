"""``zoo sample CHECKPOINT [OPTIONS]``: what a trained model makes, by its task's sampler.

The checkpoint names its task; the task's sampler (``sampler/<task name>``,
:class:`zoo.tasks.sampler.Sampler`) declares its options, which ``zoo sample CHECKPOINT --help``
lists, and makes the files. ``zoo list 'sampler/*'`` lists the tasks that have one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sample",
        help="what a trained model makes: a shape from a grasp, shapes of a class, a rollout, "
        "tactile properties, grasps on a mesh (by the checkpoint's task)",
        description="Hand a checkpoint to its task's sampler. `zoo sample CHECKPOINT --help` "
        "lists that sampler's options; `zoo list 'sampler/*'` the tasks that have one.",
    )
    p.add_argument("checkpoint", type=Path, help="a zoo checkpoint (.ckpt)")
    p.add_argument(
        "options",
        nargs=argparse.REMAINDER,
        help="the sampler's options, and --out FOLDER (default: samples/)",
    )


class _OptionParser(argparse.ArgumentParser):
    """A sampler's options: a bad one is a :class:`UsageError` (one line, exit status 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (`{self.prog} --help` lists the options)")


def run(args: argparse.Namespace) -> int:
    from zoo.checkpoint import load
    from zoo.recipe import Recipe
    from zoo.registry import SAMPLERS

    task = load(args.checkpoint)
    name = Recipe.from_yaml(task.recipe_yaml or "").task_name
    if name not in SAMPLERS:
        raise UsageError(
            f"{args.checkpoint} is a task/{name} checkpoint, which has no sampler; tasks with "
            f"one: {', '.join(SAMPLERS.names())} (a plugin registers one as sampler/{name})"
        )
    sampler = SAMPLERS.get(name)()
    parser = _OptionParser(
        prog=f"zoo sample {args.checkpoint}", description=f"task/{name}: {sampler.summary}"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("samples"), help="folder for the files (samples/)"
    )
    sampler.add_arguments(parser)
    options = parser.parse_args(args.options)
    options.checkpoint = args.checkpoint
    for path in sampler.sample(task, options):
        print(f"wrote {path}")
    return 0
