"""Which shapes make each split: procedural families and seeds, or a user's mesh files.

Every system whose data are shapes (the grasp data, the voxel grids, the grasp views, ACRONYM's
meshes) draws its splits here, so that one seed gives the same shapes in each: the training
families alternate over ``n_shapes`` shapes, a seeded permutation picks the val ones, and a
held-out family only appears in ``heldout``.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from zoo.errors import UsageError
from zoo.geometry.mesh_io import load_mesh
from zoo.geometry.shapes import FAMILIES, make_shape


@dataclass(frozen=True)
class ShapeSpec:
    """One shape to prepare: a procedural family and seed, or a mesh file."""

    family: str
    seed: tuple[int, ...]
    path: str | None = None

    @property
    def label(self) -> str:
        """How an error names the shape: its mesh file, or its family and seed."""
        if self.path is not None:
            return f"mesh file {self.path}"
        return f"procedural shape {self.family!r} seed {self.seed}"

    def mesh(self, margin: float, repair: bool) -> trimesh.Trimesh:
        if self.path is not None:
            return load_mesh(self.path, repair=repair, margin=margin)
        return make_shape(self.family, np.random.default_rng(self.seed), margin=margin)


def check_split_settings(
    families: Sequence[str],
    heldout_family: str | None,
    procedural: bool,
    val_fraction: float,
    n_shapes: int,
) -> None:
    """Refuse families, a held-out family and split sizes that cannot make the splits of
    :func:`procedural_specs` (``procedural``: the shapes are procedural, not the user's files).

    Raises:
        ValueError: naming the setting to change.
    """
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown families {unknown}; choose from {', '.join(FAMILIES)}")
    if procedural and heldout_family is not None and heldout_family not in families:
        raise ValueError(
            f"heldout_family {heldout_family!r} is not one of families {list(families)}"
        )
    if procedural and not [f for f in families if f != heldout_family]:
        raise ValueError("no family is left for training once heldout_family is removed")
    if not 0 < val_fraction < 1:
        raise ValueError(f"val_fraction must lie in (0, 1), got {val_fraction}")
    if n_shapes < 2:
        raise ValueError(f"n_shapes must be at least 2 (train and val), got {n_shapes}")


def procedural_specs(
    n_shapes: int,
    families: Sequence[str],
    heldout_family: str | None,
    n_heldout: int,
    val_fraction: float,
    seed: int,
) -> dict[str, list[ShapeSpec]]:
    """Shapes of each split: the training families alternate over ``n_shapes`` shapes, of which
    a ``val_fraction`` (chosen by a seeded permutation) are val; the held-out family only
    appears in ``heldout``."""
    train_families = [f for f in families if f != heldout_family]
    specs = [
        ShapeSpec(train_families[i % len(train_families)], (seed, 0, i)) for i in range(n_shapes)
    ]
    order = np.random.default_rng((seed, 1)).permutation(n_shapes)
    n_val = max(1, round(val_fraction * n_shapes))
    val = sorted(order[:n_val].tolist())
    train = sorted(order[n_val:].tolist())
    heldout = (
        [ShapeSpec(heldout_family, (seed, 2, i)) for i in range(n_heldout)]
        if heldout_family
        else []
    )
    return {"train": [specs[i] for i in train], "val": [specs[i] for i in val], "heldout": heldout}


def mesh_file_specs(
    pattern: str,
    heldout_family: str | None,
    val_fraction: float,
    seed: int,
    option: str = "meshes",
    example: str = "meshes/**/*.obj",
    family_of: Callable[[Path], str] | None = None,
) -> dict[str, list[ShapeSpec]]:
    """Shapes from the user's files (``option``: the data setting that names them, for errors);
    a file's family is ``family_of(path)``, by default the name of its folder, so that a
    ShapeNet-like tree ``meshes/<category>/<id>.obj`` keeps its categories."""
    paths = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
    if not paths:
        raise UsageError(
            f"data.{option}={pattern!r} matches no file; give a glob such as {example!r}"
        )
    family_of = family_of or (lambda path: path.parent.name or "meshes")
    specs = [ShapeSpec(family_of(Path(p)), (seed, 3, i), p) for i, p in enumerate(paths)]
    heldout = [s for s in specs if s.family == heldout_family]
    rest = [s for s in specs if s.family != heldout_family]
    if len(rest) < 2:
        raise UsageError(
            f"data.{option}={pattern!r}: need at least 2 files outside the held-out family"
        )
    order = np.random.default_rng((seed, 1)).permutation(len(rest))
    n_val = max(1, round(val_fraction * len(rest)))
    return {
        "train": [rest[i] for i in sorted(order[n_val:])],
        "val": [rest[i] for i in sorted(order[:n_val])],
        "heldout": heldout,
    }
