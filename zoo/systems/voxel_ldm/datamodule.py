"""Occupancy grids of shapes with their class, prompts and views, ``datamodule/voxels``: the
pre-grasp paper's voxel data.

The shapes are drawn as the grasp data's are (:mod:`zoo.data.shape_specs`): the same
procedural families, seeds and splits (so shape from grasp's random-number stream, data and
results do not move), or the user's mesh files (``meshes``, family from the folder name), or the user's
own grids (``grids``: ``.npy`` files of 0/1 values). Each shape is voxelised into an ``R^3``
occupancy grid by open3d's ray casting and stored in zoo's cache
(:mod:`zoo.data.cache`) under ``$ZOO_CACHE/data/<data-hash>/``:

=======  ========================  ==============================================
key      shape, dtype              meaning
=======  ========================  ==============================================
grid     (S, ceil(R^3/8)) uint8    packed occupancy grid, ``[x, y, z]`` C order
family   (S,) int16                the class: index into ``meta.json``'s families
prompt   (S, P, L) int16           ``P`` phrasings of the shape's text prompt, as
                                   token ids of :mod:`zoo.geometry.prompts`
views    (S, V, 4, 64, 64) uint8   depth + normal views from fixed cameras
                                   (:mod:`zoo.systems.voxel_ldm.views`, encoded)
=======  ========================  ==============================================

The prompts come from the generator's parameters and the grid's bounding box (a user's mesh or
grid file has only its family, the folder's name, and the proportions); the views are rendered
from the mesh (a grid file: from its marching-cubes surface).

An item is ``grid (R, R, R)`` bool, ``family ()``, ``index ()`` (the shape in its split),
``prompt (L,)`` int64 (in training a seeded random phrasing a shape and epoch, in evaluation
phrasing ``index % P``) and ``views (V, 4, 64, 64)`` float32 (decoded,
:func:`zoo.systems.voxel_ldm.views.decode_views`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from zoo.data.cache import CacheWriter
from zoo.data.shape_specs import (
    ShapeSpec,
    check_split_settings,
    mesh_file_specs,
    procedural_specs,
    val_count,
)
from zoo.data.split_data import PreparedDataModule, check_test_size, data_config
from zoo.errors import UsageError
from zoo.geometry.mesh_io import MeshError
from zoo.geometry.meshing import grid_to_mesh
from zoo.geometry.occupancy import OccupancyOracle, occupancy_grid
from zoo.geometry.prompts import grid_extents, shape_prompts, tokenize
from zoo.geometry.shapes import FAMILIES
from zoo.registry import DATAMODULES
from zoo.systems.voxel_ldm.views import decode_views, encode_views, render_views

log = logging.getLogger("zoo")

FORMAT_VERSION = 3
KEYS = ("grid", "family", "prompt", "views")


class VoxelSplit:
    """One split's packed grids and classes, in memory."""

    def __init__(self, arrays: dict[str, np.ndarray], families: list[str], resolution: int) -> None:
        self.arrays = arrays
        self.families = families
        self.resolution = resolution

    def __len__(self) -> int:
        return len(self.arrays["family"])

    def grid(self, i: int) -> np.ndarray:
        """Occupancy grid ``(R, R, R)`` bool of shape ``i``, indexed ``[x, y, z]``."""
        r = self.resolution
        return np.unpackbits(self.arrays["grid"][i], count=r**3).reshape(r, r, r).astype(bool)

    def grids(self, indices: Sequence[int] | None = None) -> np.ndarray:
        """Occupancy grids ``(n, R, R, R)`` bool (``None``: all)."""
        chosen = range(len(self)) if indices is None else indices
        r = self.resolution
        if len(chosen) == 0:
            return np.zeros((0, r, r, r), dtype=bool)
        return np.stack([self.grid(int(i)) for i in chosen])


class VoxelDataset(Dataset):
    """The items of one split (module docstring). A training key is an ``(epoch, index)`` pair
    (:class:`~zoo.data.samplers.EpochShuffleSampler`), whose prompt phrasing is drawn
    from ``(seed, epoch, index)``; an evaluation key is the index, phrasing ``index % P``."""

    def __init__(self, split: VoxelSplit, seed: int = 0) -> None:
        self.split = split
        self.seed = seed

    def __len__(self) -> int:
        return len(self.split)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        arrays = self.split.arrays
        n_phrasings = arrays["prompt"].shape[1]
        if isinstance(key, tuple):
            epoch, i = key
            phrasing = int(np.random.default_rng((self.seed, 7, epoch, i)).integers(n_phrasings))
        else:
            i, phrasing = key, key % n_phrasings
        return {
            "grid": torch.from_numpy(self.split.grid(i)),
            "family": torch.tensor(int(arrays["family"][i])),
            "index": torch.tensor(i),
            "prompt": torch.from_numpy(arrays["prompt"][i, phrasing].astype(np.int64)),
            "views": torch.from_numpy(decode_views(arrays["views"][i])),
        }


def read_grid_file(path: str, resolution: int) -> np.ndarray:
    """A user's grid file: a ``.npy`` array ``(R, R, R)`` of 0/1 values, as bool.

    Raises:
        UsageError: not readable, another shape, or values other than 0 and 1 (naming the file).
    """
    try:
        grid = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise UsageError(f"grid file {path}: not a readable .npy array ({exc})") from exc
    r = resolution
    if grid.shape != (r, r, r):
        raise UsageError(
            f"grid file {path}: shape {grid.shape}, expected ({r}, {r}, {r}) (data.resolution)"
        )
    if grid.dtype != bool and not np.isin(grid, (0, 1)).all():
        raise UsageError(f"grid file {path}: values other than 0 and 1; store occupancy as 0/1")
    return grid.astype(bool)


def voxelize(job: tuple[ShapeSpec, int, float, bool, bool]) -> dict[str, np.ndarray]:
    """One shape's arrays of the module docstring, without the split axis (a worker's job:
    spec, resolution, margin, repair, is a grid file)."""
    spec, resolution, margin, repair, is_grid = job
    parameters: dict[str, object] = {"family": spec.family}
    if is_grid:
        grid = read_grid_file(spec.path, resolution)
        mesh = grid_to_mesh(grid)  # the views' surface; None for an empty grid
        oracle = None if mesh is None else OccupancyOracle(mesh)
    else:
        try:
            mesh = spec.mesh(margin, repair)
        except MeshError as exc:
            raise UsageError(str(exc)) from exc
        parameters.update(mesh.metadata.get("parameters", {}))
        oracle = OccupancyOracle(mesh)
        grid = occupancy_grid(oracle, resolution)
    if oracle is None or not grid.any():
        raise UsageError(f"{spec.label}: an empty grid at resolution {resolution}")
    extents = grid_extents(grid)
    prompts = [tokenize(p)[0] for p in shape_prompts(parameters, extents)]
    return {
        "grid": np.packbits(grid.reshape(-1)),
        "prompt": np.stack(prompts).astype(np.int16),
        "views": encode_views(render_views(oracle)),
    }


@DATAMODULES.register("voxels")
class VoxelDataModule(PreparedDataModule):
    """Occupancy grids with their class (module docstring), standing in for the pre-grasp paper's
    voxelised Objaverse objects.

    Args:
        n_shapes: procedural shapes of the training families (train + val).
        val_fraction: share of them in the val split.
        n_test: shapes of the training families in test (``null``: as many as val; never
            fewer).
        families: procedural families (``zoo.geometry.FAMILIES``); the family is the class.
        heldout_family: family kept out of train, val and test (``null``: none); it has no class
            to condition on, so it is evaluated unconditionally.
        n_heldout: shapes of the held-out family, half in ood_val, half in ood_test.
        meshes: glob of mesh files instead of procedural shapes (family: the folder's name).
        grids: glob of ``.npy`` grid files ``(R, R, R)`` of 0/1 values instead (family: the
            folder's name).
        repair: try to repair mesh files that are not watertight instead of refusing them.
        resolution: voxels per side ``R``.
        margin: free border between a shape's bounding box and the cube.
        seed: seed of shape generation and splits.
        batch_size: shapes per batch.
        num_workers: DataLoader worker processes.
        prepare_workers: processes that voxelise (``null``: one per core).
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "n_shapes=9",
        "n_heldout=2",
        "val_fraction=0.34",
        "resolution=16",
        "batch_size=4",
    )

    #: 2: the test, ood_val and ood_test splits (before: val and the held-out family whole)
    generator_version = 2
    cache_name = "voxels"
    format_version = FORMAT_VERSION
    prepared_what = "grids"
    meta_lists = ("families",)
    stored_items = "grids"

    def __init__(
        self,
        n_shapes: int = 2000,
        val_fraction: float = 0.1,
        n_test: int | None = None,
        families: tuple[str, ...] = FAMILIES,
        heldout_family: str | None = "composite",
        n_heldout: int = 100,
        meshes: str | None = None,
        grids: str | None = None,
        repair: bool = False,
        resolution: int = 32,
        margin: float = 0.05,
        seed: int = 0,
        batch_size: int = 32,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        if meshes is not None and grids is not None:
            raise ValueError("give data.meshes or data.grids, not both")
        procedural = meshes is None and grids is None
        check_split_settings(families, heldout_family, procedural, val_fraction, n_shapes)
        if procedural:
            check_test_size(n_test, val_count(n_shapes, val_fraction))
        if resolution < 2:
            raise ValueError(f"resolution must be at least 2, got {resolution}")
        loader_only = ("batch_size", "num_workers", "prepare_workers")
        self.config = data_config(VoxelDataModule, locals(), loader_only)
        self.config["families"] = list(families)
        self.resolution = resolution
        self.prepare_workers = prepare_workers
        self.splits: dict[str, VoxelSplit] = {}
        self.meta: dict[str, Any] = {}

    # -- preparation ------------------------------------------------------------------------------

    def _specs(self) -> dict[str, list[ShapeSpec]]:
        c = self.config
        if c["grids"] is not None:
            return mesh_file_specs(
                c["grids"], c["heldout_family"], c["val_fraction"], c["seed"], "grids",
                "grids/**/*.npy", test_splits=True, n_test=c["n_test"],
            )  # fmt: skip
        if c["meshes"] is not None:
            return mesh_file_specs(
                c["meshes"], c["heldout_family"], c["val_fraction"], c["seed"],
                test_splits=True, n_test=c["n_test"],
            )  # fmt: skip
        return procedural_specs(
            c["n_shapes"], c["families"], c["heldout_family"], c["n_heldout"],
            c["val_fraction"], c["seed"], test_splits=True, n_test=c["n_test"],
        )  # fmt: skip

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        c = self.config
        specs = self._specs()
        families = sorted({s.family for split in specs.values() for s in split})
        is_grid = c["grids"] is not None
        jobs = [
            (spec, c["resolution"], c["margin"], c["repair"], is_grid)
            for split in specs.values()
            for spec in split
        ]
        log.info("data: voxelising %d shapes into %s", len(jobs), self.cache.folder)
        shapes = self.prepare_map(
            voxelize, jobs, "voxelising and rendering shapes", "shape", progress
        )
        counts = {}
        for split, split_specs in specs.items():
            if not split_specs:
                continue
            records = [next(shapes) for _ in split_specs]
            arrays = {k: np.stack([r[k] for r in records]) for k in records[0]}
            arrays["family"] = np.asarray(
                [families.index(s.family) for s in split_specs], dtype=np.int16
            )
            writer.write_arrays(f"{split}.npz", arrays)
            counts[split] = len(split_specs)
        writer.meta = {"config": c, "families": families, "counts": counts}

    def _split_of(self, split: str, arrays: dict[str, np.ndarray], count: int) -> VoxelSplit | None:
        if set(arrays) != set(KEYS) or len(arrays["family"]) != count:
            return None
        return VoxelSplit(arrays, self.meta["families"], self.resolution)

    # -- what the voxel tasks read ----------------------------------------------------------------

    @property
    def families(self) -> list[str]:
        """The class names; a batch's ``family`` indexes them."""
        self.setup()
        return list(self.meta["families"])

    def grids(self, split: str, indices: Sequence[int] | None = None) -> np.ndarray:
        """Occupancy grids ``(n, R, R, R)`` bool of ``split`` (``None``: all)."""
        return self._split(split).grids(indices)

    def labels(self, split: str) -> np.ndarray:
        """Each shape's class ``(n,)`` int, in the order of ``split``."""
        return self._split(split).arrays["family"].astype(np.int64)

    def prompts(self, split: str) -> np.ndarray:
        """Each shape's prompt phrasings ``(n, P, L)`` int64 token ids, in the order of
        ``split``."""
        return self._split(split).arrays["prompt"].astype(np.int64)

    def views(self, split: str, indices: Sequence[int] | None = None) -> np.ndarray:
        """Encoded views ``(n, V, 4, 64, 64)`` uint8 of ``split`` (``None``: all)."""
        views = self._split(split).arrays["views"]
        return views if indices is None else views[np.asarray(indices, dtype=np.int64)]

    def dataset(self, split: str) -> VoxelDataset:
        return VoxelDataset(self._split(split), self.config["seed"])

    def describe(self) -> dict[str, str]:
        """Shapes a split, for ``zoo prepare``."""
        self.setup()
        return {s: f"{len(v)} shapes" for s, v in self.splits.items()}

    def write_preview(self, path: Path, per_family: int = 4) -> Path:
        """A picture of the first ``per_family`` training grids of every family, a row each."""
        from zoo.systems.voxel_ldm.voxel_grids import plot_grid_rows

        labels = self.labels("train")
        rows = {
            name: list(self.grids("train", np.flatnonzero(labels == c)[:per_family].tolist()))
            for c, name in enumerate(self.families)
            if (labels == c).any()
        }
        return plot_grid_rows(rows, path, title="training grids by family")
