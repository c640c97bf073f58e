"""What the shape-from-grasp tasks (``task/vae``, ``task/latent_flow``) ask of their datamodule.

A task reads whole splits through these methods, never through a datamodule's own attributes,
so any datamodule that has them (the built-in ``datamodule/grasps``, or a plugin's loader of
real grasp data) feeds both stages. The array keys and shapes are those of docs/DATA.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np


class ShapeData(Protocol):
    """Shapes with their grasps, by split (``train``, ``val``, ``heldout``)."""

    @property
    def eval_splits(self) -> list[str]:
        """The splits evaluated after training, in the order of the test dataloaders."""
        ...

    def split_arrays(self, split: str, keys: Sequence[str]) -> dict[str, np.ndarray]:
        """The arrays ``keys`` of every shape of ``split``, first axis the shape (docs/DATA.md)."""
        ...

    def shape_grids(self, split: str, indices: Sequence[int]) -> np.ndarray:
        """The occupancy grids ``(n, R, R, R)`` bool of the shapes ``indices`` of ``split``."""
        ...

    def family_names(self, split: str) -> list[str]:
        """Each shape's family name, in the order of the split."""
        ...


#: what the shape tasks read of their datamodule's class (their ``datamodule_needs``), and the
#: data that has it (their ``datamodule_reads``)
MEMBERS = tuple(name for name in vars(ShapeData) if not name.startswith("_"))
READS = "shapes with their grasps (datamodule/grasps; shape_data.ShapeData)"
