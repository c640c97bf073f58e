"""Which shapes make each split: procedural families and seeds, or a user's mesh files.

Every system whose data are shapes (the grasp data, the voxel grids, the grasp views, ACRONYM's
meshes) draws its splits here, so that one seed gives the same shapes in each: the training
families alternate over ``n_shapes`` shapes, a seeded permutation picks the val ones, and a
held-out family only appears in ``heldout``.

With ``test_splits`` (the layout a system reports from; :data:`TEST_LAYOUT`), ``test`` holds
fresh shapes of the training families, drawn the same way (the families alternate), as many as
val unless said otherwise, and the held-out family is cut in two: ``ood_val`` (the shapes
``heldout`` had, which earlier settings were chosen on) and ``ood_test`` (fresh ones). Every
shape is named by its seed ``(data seed, stream, index)``, one stream a split, so no shape is
in two splits.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from zoo.data.split_data import check_test_size, ood_half_size, ood_halves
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


#: the splits of a system that reports on test: fit on train, choose on val and ood_val,
#: report test and ood_test
TEST_LAYOUT = ("train", "val", "test", "ood_val", "ood_test")
#: the seed streams of the procedural splits (the second number of a shape's seed)
_STREAM = {"pool": 0, "heldout": 2, "test": 5, "ood_test": 6}


def val_count(n: int, val_fraction: float) -> int:
    """How many of ``n`` shapes (or files) are val: ``val_fraction`` of them, at least one."""
    return max(1, round(val_fraction * n))


def procedural_specs(
    n_shapes: int,
    families: Sequence[str],
    heldout_family: str | None,
    n_heldout: int,
    val_fraction: float,
    seed: int,
    test_splits: bool = False,
    n_test: int | None = None,
) -> dict[str, list[ShapeSpec]]:
    """Shapes of each split: the training families alternate over ``n_shapes`` shapes, of which
    a ``val_fraction`` (chosen by a seeded permutation) are val; the held-out family only
    appears in ``heldout``.

    With ``test_splits`` the splits are :data:`TEST_LAYOUT`: ``n_test`` (``None``: as many as
    val) fresh shapes of the training families are ``test``, and the ``n_heldout`` shapes of the
    held-out family are halved: ``ood_val`` keeps the first half of ``heldout``'s, ``ood_test``
    draws as many fresh ones.
    """
    train_families = [f for f in families if f != heldout_family]

    def family_shapes(family_of: Callable[[int], str], stream: int, n: int) -> list[ShapeSpec]:
        return [ShapeSpec(family_of(i), (seed, stream, i)) for i in range(n)]

    def alternating(i: int) -> str:
        return train_families[i % len(train_families)]

    specs = family_shapes(alternating, _STREAM["pool"], n_shapes)
    order = np.random.default_rng((seed, 1)).permutation(n_shapes)
    n_val = val_count(n_shapes, val_fraction)
    splits = {
        "train": [specs[i] for i in sorted(order[n_val:].tolist())],
        "val": [specs[i] for i in sorted(order[:n_val].tolist())],
    }

    def held(i: int) -> str:
        return str(heldout_family)

    if not test_splits:
        splits["heldout"] = (
            family_shapes(held, _STREAM["heldout"], n_heldout) if heldout_family else []
        )
        return splits
    splits["test"] = family_shapes(alternating, _STREAM["test"], check_test_size(n_test, n_val))
    half = ood_half_size(n_heldout) if heldout_family else 0
    splits["ood_val"] = family_shapes(held, _STREAM["heldout"], half)
    splits["ood_test"] = family_shapes(held, _STREAM["ood_test"], half)
    return splits


def mesh_file_specs(
    pattern: str,
    heldout_family: str | None,
    val_fraction: float,
    seed: int,
    option: str = "meshes",
    example: str = "meshes/**/*.obj",
    family_of: Callable[[Path], str] | None = None,
    test_splits: bool = False,
    n_test: int | None = None,
) -> dict[str, list[ShapeSpec]]:
    """Shapes from the user's files (``option``: the data setting that names them, for errors);
    a file's family is ``family_of(path)``, by default the name of its folder, so that a
    ShapeNet-like tree ``meshes/<category>/<id>.obj`` keeps its categories. With
    ``test_splits``, :data:`TEST_LAYOUT`: val and test (``n_test``, ``None``: as many as val)
    from one seeded permutation of the files outside the held-out family, and the held-out
    family's files halved at random into ``ood_val`` and ``ood_test``."""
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
    n_val = val_count(len(rest), val_fraction)
    if not test_splits:
        return {
            "train": [rest[i] for i in sorted(order[n_val:])],
            "val": [rest[i] for i in sorted(order[:n_val])],
            "heldout": heldout,
        }
    n_test = check_test_size(n_test, n_val)
    if n_val + n_test >= len(rest):
        raise UsageError(
            f"data.{option}={pattern!r}: {len(rest)} files outside the held-out family leave "
            f"none for training after {n_val} val and {n_test} test ones; add files or lower "
            "data.val_fraction / data.n_test"
        )
    ood_val, ood_test = ood_halves(len(heldout), seed)
    return {
        "train": [rest[i] for i in sorted(order[n_val + n_test :])],
        "val": [rest[i] for i in sorted(order[:n_val])],
        "test": [rest[i] for i in sorted(order[n_val : n_val + n_test])],
        "ood_val": [heldout[i] for i in ood_val],
        "ood_test": [heldout[i] for i in ood_test],
    }
