"""What ``zoo sample`` does with a checkpoint: its task's :class:`Sampler`.

A sampler is registered under the name of the task whose checkpoints it samples
(``sampler/latent_flow`` samples ``task/latent_flow`` checkpoints), so that a plugin's task gets
one by an entry point ``"sampler/<task name>" = "mypkg.sample:MySampler"``. ``zoo sample CKPT
[OPTIONS]`` loads the checkpoint, finds its task's sampler, parses ``OPTIONS`` with the options
the sampler declares (``zoo sample CKPT --help`` lists them, with the sampler's help text) and
calls :meth:`Sampler.sample`.

Example::

    from zoo.registry import SAMPLERS
    from zoo.tasks.sampler import Sampler

    @SAMPLERS.register("my_task")
    class MySampler(Sampler):
        summary = "ten draws of the model as a .npz"

        def add_arguments(self, parser):
            parser.add_argument("--count", type=int, default=10, help="draws")

        def sample(self, task, args):
            path = args.out / "draws.npz"
            ...
            return [path]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from zoo.tasks.base import Task


class Sampler:
    """``zoo sample`` for the checkpoints of one task (or several, registered under each name).

    ``args`` always holds ``checkpoint`` (the file) and ``out`` (the folder for the files, from
    ``--out``, default ``samples/``) beside the options of :meth:`add_arguments`.
    """

    zoo_kind = "sampler"
    #: what the sampler makes, one line: the description of ``zoo sample CKPT --help``
    summary: str = ""
    #: options of a ``zoo sample`` at a tiny size, for the contract test of every task;
    #: ``{box_mesh}`` stands for a watertight box mesh file that the test writes
    tiny_arguments: tuple[str, ...] = ()

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the options ``zoo sample`` takes for this task (``--out`` is everyone's)."""

    def sample(self, task: Task, args: argparse.Namespace) -> list[Path]:
        """Make what the trained ``task`` makes into ``args.out``; the files written, which
        ``zoo sample`` lists after what the sampler printed.

        Raises:
            UsageError: an option that cannot work (a missing file, an index out of range),
                before anything is written.
        """
        raise NotImplementedError(f"{type(self).__name__}.sample")
