"""The built-in grasp dataset as a LightningDataModule (``datamodule/grasps``)."""

from __future__ import annotations

import inspect
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch.utils.data import Dataset

from zoo.data.cache import CacheFolder, CacheWriter
from zoo.data.shape_specs import (
    check_split_settings,
    mesh_file_specs,
    procedural_specs,
    val_count,
)
from zoo.data.split_data import SplitDataModule, check_test_size, versioned_key
from zoo.geometry.shapes import FAMILIES
from zoo.paths import cache_root
from zoo.registry import DATAMODULES
from zoo.systems.shape_from_grasp.grasp_data import (
    FORMAT_VERSION,
    PreparedSplit,
    PrepareSettings,
    read_prepared,
    write_dataset,
)

log = logging.getLogger("zoo")

_PER_GRASP = (
    "contacts",
    "normals",
    "contact_mask",
    "fingertips",
    "fingertip_rot",
    "base_pose",
    "hand_config",
)


#: settings added after datasets were prepared without them: at these values they are left out
#: of the data hash, so that those datasets stay valid
_DATA_DEFAULTS = {
    "n_test": None,
    "surface_sampler": "uniform",
    "sharp_angle": 30.0,
    "free_points": 0,
    "eval_grasps_per_shape": None,
}
#: per-grasp arrays an item takes from its grasp only where the dataset has them
_OPTIONAL_PER_GRASP = ("free_points", "free_mask")


class ShapeGraspDataset(Dataset):
    """Items of one split, one per shape, each with one of its grasps.

    A training item takes a random valid grasp of its shape (so each epoch sees every grasp in
    turn, on average), drawn from ``(seed, epoch, index)`` when the key is an ``(epoch, index)``
    pair (see :class:`~zoo.data.samplers.EpochShuffleSampler`): the same grasp whatever the
    worker processes or a resume; an evaluation item always takes the shape's first valid grasp.

    Item keys and shapes (``P`` query points, ``K`` contact slots, ``R`` grid resolution):
    ``points (P, 3)``, ``occ (P,)`` bool, ``contacts (K, 3)``, ``normals (K, 3)``,
    ``contact_mask (K,)`` bool, ``fingertips (4, 3)``, ``fingertip_rot (4, 3, 3)``,
    ``base_pose (4, 4)``, ``hand_config (18,)``, ``index ()`` (the shape), ``grasp ()`` (which
    of its grasps), ``family ()``, with ``free_points > 0`` also ``free_points (F, 3)`` and
    ``free_mask (F,)``, and with
    ``with_grid`` (evaluation splits) also ``grid (R, R, R)`` bool and ``surface (N, 3)``
    surface samples.
    """

    def __init__(
        self, split: PreparedSplit, random_grasp: bool, with_grid: bool, seed: int = 0
    ) -> None:
        self.split = split
        self.random_grasp = random_grasp
        self.with_grid = with_grid
        self.seed = seed
        a = split.arrays
        self._valid = [np.flatnonzero(m) for m in a["grasp_mask"]]

    def __len__(self) -> int:
        return len(self.split)

    def _grasp_of(self, epoch: int, i: int) -> int:
        """The grasp item ``i`` takes in ``epoch``: drawn from its own key under
        ``random_grasp``, else the shape's first valid one (0 for a shape without any: a padded,
        all-masked slot)."""
        valid = self._valid[i]
        if len(valid) == 0:
            return 0
        if self.random_grasp:
            return int(valid[np.random.default_rng((self.seed, epoch, i)).integers(len(valid))])
        return int(valid[0])

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.assemble([key]).items()}

    def __getitems__(self, keys: Sequence[int | tuple[int, int]]) -> dict[str, torch.Tensor]:
        """What the DataLoader calls with a batch's keys: the batch assembled at once
        (:meth:`assemble`; :func:`zoo.data.samplers.collate_items` passes it through)."""
        return self.assemble(keys)

    def assemble(self, keys: Sequence[int | tuple[int, int]]) -> dict[str, torch.Tensor]:
        """A batch of items, ``(B, ...)`` each key, assembled at once: one index a key, what
        ``default_collate`` of the items one by one gives at a quarter of the time."""
        pairs = [key if isinstance(key, tuple) else (0, key) for key in keys]
        a = self.split.arrays
        i = np.array([item for _, item in pairs], dtype=np.int64)
        g = np.array([self._grasp_of(epoch, item) for epoch, item in pairs], dtype=np.int64)
        batch = {
            "points": torch.from_numpy(a["points"][i]),
            "occ": torch.from_numpy(a["occ"][i]),
            "index": torch.from_numpy(i),
            "grasp": torch.from_numpy(g),
            "family": torch.from_numpy(a["family"][i].astype(np.int64)),
            **{
                k: torch.from_numpy(a[k][i, g])
                for k in (*_PER_GRASP, *_OPTIONAL_PER_GRASP)
                if k in a
            },
        }
        if self.with_grid:
            batch["grid"] = torch.from_numpy(np.stack([self.split.grid(j) for j in i]))
            batch["surface"] = torch.from_numpy(a["surface"][i])
        return batch


@DATAMODULES.register("grasps")
class GraspDataModule(SplitDataModule):
    """Procedural shapes with simulated grasps, standing in for the paper's ShapeNet grasps.

    Shapes alternate over ``families`` (less ``heldout_family``) and are split by shape into
    train and val; ``test`` holds fresh shapes drawn the same way. ``heldout_family`` shapes,
    never seen in training (the paper's out-of-distribution question, Fig. 7), form ``ood_val``
    and ``ood_test`` (:func:`zoo.data.shape_specs.procedural_specs`). ``best.ckpt`` and every
    setting are chosen on val (and ood_val); ``zoo fit`` reports test and ood_test. With
    ``meshes`` (a glob), the user's mesh files replace the procedural shapes; a file's family is
    its folder's name.

    Args:
        n_shapes: procedural shapes of the training families (train + val).
        val_fraction: share of them in the val split.
        families: procedural families to draw from (see ``zoo.geometry.FAMILIES``).
        heldout_family: family kept out of train, val and test (``null``: none).
        n_heldout: shapes of the held-out family, half in ood_val, half in ood_test.
        n_test: shapes of the training families in test (``null``: as many as val; never
            fewer).
        meshes: glob of mesh files to use instead of procedural shapes.
        repair: try to repair mesh files that are not watertight instead of refusing them.
        n_uniform: query points per shape drawn uniformly in the cube.
        n_surface: query points per shape drawn near the surface.
        surface_std: standard deviation of the near-surface offsets (cube side 1).
        surface_sampler: where the near-surface points start: ``uniform`` surface samples or
            ``sharp_edges`` (half on the salient edges, Dora's sharp edge sampling;
            :func:`zoo.geometry.occupancy.sample_query_points`).
        sharp_angle: dihedral angle, degrees, above which an edge is salient.
        grid_resolution: voxels per side of the ground-truth occupancy grid.
        n_surface_samples: surface points per shape for evaluation.
        grasps_per_shape: grasps simulated per shape.
        eval_grasps_per_shape: grasps simulated per shape of every split but train (``null``:
            as ``grasps_per_shape``), for evaluations that touch a shape several times.
        max_contacts: contact slots per grasp (padded, with a mask).
        free_points: free-space points kept per grasp: where the closing fingers swept without
            touching, at least 0.01 from the surface (:func:`zoo.geometry.simulate_grasps`;
            0: none).
        min_quality: grasp quality threshold (``null``: the simulator's default).
        margin: free border between a shape's bounding box and the cube.
        seed: seed of shape generation, splits and grasps.
        batch_size: shapes per batch.
        num_workers: DataLoader worker processes.
        prepare_workers: processes that prepare the dataset (``null``: one per core); the
            result does not depend on it.
    """

    #: 2: the test, ood_val and ood_test splits (before: val and the held-out family whole)
    generator_version = 2
    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "n_shapes=8",
        "n_heldout=4",  # 2 in ood_val, 2 in ood_test
        "grid_resolution=8",
        "n_surface_samples=64",
        "grasps_per_shape=2",
        "eval_grasps_per_shape=3",
        "free_points=8",
        "batch_size=4",
    )

    def __init__(
        self,
        n_shapes: int = 2000,
        val_fraction: float = 0.1,
        families: tuple[str, ...] = FAMILIES,
        heldout_family: str | None = "composite",
        n_heldout: int = 100,
        n_test: int | None = None,
        meshes: str | None = None,
        repair: bool = False,
        n_uniform: int = 512,
        n_surface: int = 512,
        surface_std: float = 0.02,
        surface_sampler: Literal["uniform", "sharp_edges"] = "uniform",
        sharp_angle: float = 30.0,
        grid_resolution: int = 32,
        n_surface_samples: int = 2048,
        grasps_per_shape: int = 4,
        eval_grasps_per_shape: int | None = None,
        max_contacts: int = 16,
        free_points: int = 0,
        min_quality: float | None = None,
        margin: float = 0.05,
        seed: int = 0,
        batch_size: int = 32,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        check_split_settings(families, heldout_family, meshes is None, val_fraction, n_shapes)
        if meshes is None:
            check_test_size(n_test, val_count(n_shapes, val_fraction))
        counts = {
            "batch_size": batch_size,
            "grid_resolution": grid_resolution,
            "grasps_per_shape": grasps_per_shape,
            "max_contacts": max_contacts,
            "n_surface_samples": n_surface_samples,
        }
        for key, value in counts.items():
            if value < 1:
                raise ValueError(f"{key} must be at least 1, got {value}")
        if eval_grasps_per_shape is not None and eval_grasps_per_shape < 1:
            raise ValueError(
                f"eval_grasps_per_shape must be at least 1 or null, got {eval_grasps_per_shape}"
            )
        if free_points < 0:
            raise ValueError(f"free_points must be >= 0 (0: none), got {free_points}")
        if num_workers < 0 or n_uniform < 0 or n_surface < 0 or n_uniform + n_surface < 1:
            raise ValueError(
                "num_workers, n_uniform and n_surface must be >= 0, with at least one query point"
            )
        if surface_sampler not in ("uniform", "sharp_edges"):
            raise ValueError(
                f"data.surface_sampler must be 'uniform' or 'sharp_edges', got {surface_sampler!r}"
            )
        arguments = locals()
        self.config = {k: arguments[k] for k in inspect.signature(GraspDataModule).parameters}
        self.config["families"] = list(families)
        self.settings = PrepareSettings(
            n_uniform,
            n_surface,
            surface_std,
            grid_resolution,
            n_surface_samples,
            grasps_per_shape,
            max_contacts,
            min_quality,
            margin,
            surface_sampler,
            sharp_angle,
            free_points,
            eval_grasps_per_shape,
        )
        self.splits: dict[str, PreparedSplit] = {}
        self.meta: dict[str, Any] = {}

    # -- preparation ------------------------------------------------------------------------------

    @property
    def cache_dir(self) -> Path:
        """``$ZOO_CACHE/data/<hash of this data node>``."""
        node = {k: v for k, v in self.config.items() if _DATA_DEFAULTS.get(k, ...) != v}
        return cache_root("data") / versioned_key({"name": "grasps", **node}, self)

    @property
    def cache(self) -> CacheFolder:
        """The prepared dataset's entry in zoo's cache (:mod:`zoo.data.cache`)."""
        return CacheFolder(self.cache_dir, FORMAT_VERSION)

    @property
    def points_per_shape(self) -> int:
        return self.settings.n_uniform + self.settings.n_surface

    def prepare_data(self, progress: bool = True) -> Path:
        """Prepare the dataset unless its cache exists; returns the cache folder.

        A cache folder without ``meta.json`` (not written by a preparation) is discarded with
        a warning; :meth:`setup` checks the files of a cache that looks whole.
        """
        if not self.cache.prepare(lambda writer: self._write(writer, progress)):
            log.info("data: using prepared dataset %s", self.cache_dir)
        return self.cache_dir

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        """Prepare every shape of the data node into ``writer``'s folder."""
        c = self.config
        if c["meshes"] is not None:
            specs = mesh_file_specs(
                c["meshes"], c["heldout_family"], c["val_fraction"], c["seed"],
                test_splits=True, n_test=c["n_test"],
            )  # fmt: skip
        else:
            specs = procedural_specs(
                c["n_shapes"], c["families"], c["heldout_family"], c["n_heldout"],
                c["val_fraction"], c["seed"], test_splits=True, n_test=c["n_test"],
            )  # fmt: skip
        log.info("data: preparing %s", self.cache_dir)
        meta = {"config": c, "settings": vars(self.settings)}
        workers = c["prepare_workers"] or os.cpu_count() or 1
        write_dataset(writer, specs, self.settings, c["repair"], meta, progress, workers)

    def setup(self, stage: str | None = None) -> None:
        """Prepare (unless cached) and load the splits, once; a cache whose files do not match
        their checksums is discarded with a warning and prepared again."""
        if self.splits:
            return
        self.prepare_data()
        self.splits, self.meta = self.cache.load(self._write, read_prepared)

    # -- what the shape tasks read (zoo.systems.shape_from_grasp.shape_data.ShapeData)
    # -------------------------------

    def split_arrays(self, split: str, keys: Sequence[str]) -> dict[str, np.ndarray]:
        """The arrays ``keys`` of every shape of ``split`` (the module docstring of
        :mod:`zoo.systems.shape_from_grasp.grasp_data` lists them), not copied."""
        arrays = self._split(split).arrays
        missing = [k for k in keys if k not in arrays]
        if missing:
            raise KeyError(f"split {split!r} has no arrays {missing}; it has {sorted(arrays)}")
        return {k: arrays[k] for k in keys}

    def shape_grids(self, split: str, indices: Sequence[int]) -> np.ndarray:
        """Occupancy grids ``(n, R, R, R)`` bool of the shapes ``indices`` of ``split``."""
        data = self._split(split)
        if len(indices) == 0:
            return np.zeros((0, *(data.grid_resolution,) * 3), dtype=bool)
        return np.stack([data.grid(int(i)) for i in indices])

    def family_names(self, split: str) -> list[str]:
        """Each shape's family name, in the order of ``split``."""
        data = self._split(split)
        return [data.families[f] for f in data.arrays["family"]]

    # -- loaders ----------------------------------------------------------------------------------

    def dataset(self, split: str, random_grasp: bool | None = None) -> ShapeGraspDataset:
        """The items of ``split`` (one of :data:`zoo.data.shape_specs.TEST_LAYOUT`)."""
        train = split == "train"
        return ShapeGraspDataset(
            self._split(split),
            random_grasp=train if random_grasp is None else random_grasp,
            with_grid=not train,
            seed=self.train_seed,
        )
