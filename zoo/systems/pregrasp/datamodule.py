"""Parallel-jaw grasp candidates on one depth view of each shape, judged on the true mesh,
``datamodule/grasp_views``: the pre-grasp paper's pre-grasp data.

Every shape is seen once, from a random camera on the upper hemisphere
(:mod:`zoo.systems.pregrasp.depth_view`); the seen cloud gives up to ``candidates`` antipodal
candidates (:mod:`zoo.systems.pregrasp.antipodal`), each closed on the true mesh and judged by force
closure (:mod:`zoo.systems.pregrasp.grasp_quality`). The gripper is Franka-like
(:class:`~zoo.systems.pregrasp.gripper.ParallelJawGripper`), scaled into the cube with the object:
zoo's built-in shapes span ``cube_side_m`` metres across the cube.

The shapes are those of the voxel data (:mod:`zoo.systems.voxel_ldm.datamodule`, the same
``n_shapes``, ``val_fraction``, ``heldout_family``, ``n_heldout`` and ``seed`` give the same shapes
and splits), so a voxel LDM trained on these ``train`` shapes saw exactly them. ``extra`` holds
``n_extra`` more shapes of the training families that neither saw (seeds ``(seed, 4, i)``): the
control of the pre-grasp paper's experiment; ``test`` holds ``n_test`` more (seeds ``(seed, 5,
i)``, the voxel data's test shapes first), more than the voxel data's val, so that the intervals
are narrow; the held-out family is halved into ``ood_val`` and ``ood_test``
(:func:`zoo.data.shape_specs.procedural_specs`). ``best.ckpt`` and settings are chosen on val;
``zoo fit`` reports test and ood_test. Splits are written to zoo's cache,
``S`` shapes, ``N`` cloud points and ``C`` candidate slots:

================  =====================  ==============================================
key               shape, dtype           meaning
================  =====================  ==============================================
cloud             (S, N, 3) float32      the seen points, in the object cube
cloud_normals     (S, N, 3) float32      their estimated outward normals
camera            (S, 3) float32         the camera's position
poses             (S, C, 4, 4) float32   candidates, hand -> object (zeros: padding)
widths            (S, C) float32         a seen pair's width (NaN: one contact seen)
mask              (S, C) bool            which slots hold a candidate
success           (S, C) bool            force closure on the true mesh
epsilon           (S, C) float32         the Ferrari-Canny epsilon there
collides          (S, C) bool            the open gripper meets the true mesh
between           (S, C) int16           seen points between the jaws (the paper's)
normal_angle      (S, C) float32         closing axis to true contact normals, degrees
surface_distance  (S, C) float32         pads' centre to the true surface
scale             (S,) float32           cube units a metre (the gripper's scale)
family            (S,) int16             index into ``meta.json``'s families
================  =====================  ==============================================

A training item is one candidate: ``cloud (N, 3)``, ``pose (4, 4)``, ``scale ()``, ``label ()``
(1.0 for success); an evaluation item is one shape with all its slots (the keys above without
the split axis, plus ``index``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import trimesh
from torch.utils.data import Dataset

from zoo.data.cache import BrokenCacheError, CacheFolder, CacheWriter
from zoo.data.derived import DerivedData
from zoo.data.shape_specs import ShapeSpec, check_split_settings, procedural_specs, val_count
from zoo.data.split_data import PreparedDataModule, check_test_size, data_config
from zoo.errors import RecipeError, UsageError
from zoo.geometry.mesh_io import MeshError, require_volume
from zoo.geometry.occupancy import OccupancyOracle
from zoo.geometry.shapes import FAMILIES
from zoo.registry import DATAMODULES
from zoo.systems.pregrasp.antipodal import sample_candidates
from zoo.systems.pregrasp.depth_view import depth_view, random_camera
from zoo.systems.pregrasp.grasp_quality import EPSILON_MIN, judge_grasps, mass_properties
from zoo.systems.pregrasp.gripper import BUILTIN_CUBE_SIDE_M, ParallelJawGripper

log = logging.getLogger("zoo")

FORMAT_VERSION = 1
KEYS = (
    "cloud", "cloud_normals", "camera", "poses", "widths", "mask", "success", "epsilon",
    "collides", "between", "normal_angle", "surface_distance", "scale", "family",
)  # fmt: skip
#: the per-candidate arrays of an evaluation item
SLOT_KEYS = (
    "poses", "widths", "mask", "success", "epsilon", "collides", "between", "normal_angle",
    "surface_distance",
)  # fmt: skip


@dataclass(frozen=True)
class ViewSettings:
    """What determines one shape's view and candidates (the data node, less the split sizes).

    ``opening_m``: the gripper's opening in metres; ``cube_side_m``: metres across the cube of a
    built-in shape (the gripper's scale is its inverse); the rest as
    :class:`GraspViewDataModule`'s arguments.
    """

    view_points: int = 1024
    view_resolution: int = 96
    candidates: int = 64
    approaches: int = 4
    mu: float = 0.5
    epsilon_min: float = EPSILON_MIN
    opening_m: float = 0.08
    cube_side_m: float = BUILTIN_CUBE_SIDE_M

    def gripper(self, scale: float) -> ParallelJawGripper:
        """The Franka-like gripper scaled by ``scale`` cube units a metre."""
        return ParallelJawGripper.franka(self.opening_m).scaled(scale)


def true_mesh_oracle(mesh: trimesh.Trimesh, label: str) -> OccupancyOracle:
    """The oracle of a mesh that the true-shape test may use: watertight and bounding a volume
    (winding repaired when only that is wrong; :func:`~zoo.geometry.mesh_io.require_volume`).

    Raises:
        UsageError: in one line, naming ``label``, when the mesh is not watertight: jaw closing
            and force closure cannot be judged on it.
    """
    return OccupancyOracle(require_volume(mesh, label))


def label_view(
    mesh: trimesh.Trimesh,
    scale: float,
    rng: np.random.Generator,
    s: ViewSettings,
    label: str = "mesh",
    poses: np.ndarray | None = None,
    success: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """One shape's arrays of the module docstring (no split axis, no ``family``): a view, its
    candidates (or the given ``poses (C, 4, 4)``, with their ``success (C,)`` labels when
    given, as ACRONYM's), judged on ``mesh``."""
    oracle = true_mesh_oracle(mesh, label)
    gripper = s.gripper(scale)
    view = depth_view(oracle, random_camera(rng), rng, s.view_points, s.view_resolution)
    if poses is None:
        found = sample_candidates(
            view.points, view.normals, gripper, rng, s.candidates, s.approaches, s.mu
        )
        poses, widths = found.poses, found.widths
    else:
        poses = np.asarray(poses, dtype=np.float64)
        widths = np.full(len(poses), np.nan)
    centre, radius = mass_properties(mesh)
    judged = judge_grasps(oracle, centre, radius, gripper, poses, scale, s.mu, s.epsilon_min)
    C, n = s.candidates, len(poses)
    out = {
        "cloud": view.points,
        "cloud_normals": view.normals,
        "camera": view.camera,
        "poses": np.zeros((C, 4, 4), np.float32),
        "widths": np.full(C, np.nan, np.float32),
        "mask": np.arange(C) < n,
        "success": np.zeros(C, bool),
        "epsilon": np.zeros(C, np.float32),
        "collides": np.zeros(C, bool),
        "between": np.zeros(C, np.int16),
        "normal_angle": np.full(C, np.nan, np.float32),
        "surface_distance": np.full(C, np.nan, np.float32),
        "scale": np.float32(scale),
    }
    out["poses"][:n] = poses
    out["widths"][:n] = widths
    out["success"][:n] = judged.success if success is None else np.asarray(success, bool)
    out["epsilon"][:n] = judged.epsilon
    out["collides"][:n] = judged.collides
    out["between"][:n] = gripper.points_between(view.points, poses) if n else 0
    out["normal_angle"][:n] = judged.normal_angle
    out["surface_distance"][:n] = judged.surface_distance
    return out


def _label_spec(job: tuple[ShapeSpec, ViewSettings, float, bool]) -> dict[str, np.ndarray]:
    """A worker's job: one procedural shape or mesh file, labelled."""
    spec, settings, margin, repair = job
    try:
        mesh = spec.mesh(margin, repair)
    except MeshError as exc:
        raise UsageError(str(exc)) from exc
    rng = np.random.default_rng((*spec.seed, 7))
    return label_view(mesh, 1.0 / settings.cube_side_m, rng, settings, spec.label)


def generated_mesh(grid: np.ndarray, index: int) -> trimesh.Trimesh:
    """A generated grid's truth: the largest watertight piece of its marching-cubes mesh.

    Raises:
        UsageError: the grid is empty.
    """
    from zoo.geometry.meshing import grid_to_mesh

    mesh = grid_to_mesh(grid)
    if mesh is None:
        raise UsageError(f"generated shape {index} is empty: no voxel reaches 0.5")
    return max(mesh.split(only_watertight=True), key=lambda m: m.volume, default=mesh)


def _label_grid(job: tuple[np.ndarray, int, ViewSettings, int]) -> dict[str, Any] | str:
    """A worker's job: one generated occupancy grid (its marching-cubes mesh is its truth), or
    why it cannot be labelled (empty, not watertight, unseen): a generator may draw such."""
    grid, index, settings, seed = job
    try:
        mesh = generated_mesh(grid, index)
        rng = np.random.default_rng((seed, 9, index))
        label = f"generated shape {index}"
        return label_view(mesh, 1.0 / settings.cube_side_m, rng, settings, label)
    except (UsageError, ValueError) as exc:
        return str(exc)


class GraspViewSplit:
    """One split's arrays (module docstring) and its family names."""

    def __init__(self, arrays: dict[str, np.ndarray], families: list[str]) -> None:
        self.arrays = arrays
        self.families = families

    def __len__(self) -> int:
        return len(self.arrays["cloud"])

    @property
    def candidates(self) -> np.ndarray:
        """``(K, 2)`` the (shape, slot) of every candidate."""
        return np.argwhere(self.arrays["mask"])


class CandidateDataset(Dataset):
    """Training items, one a candidate (module docstring)."""

    def __init__(self, split: GraspViewSplit) -> None:
        self.split = split
        self.index = split.candidates
        if len(self.index) == 0:
            raise RecipeError("the training split holds no grasp candidate")

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        i = key[1] if isinstance(key, tuple) else key  # the training sampler gives (epoch, i)
        s, c = self.index[i]
        a = self.split.arrays
        return {
            "cloud": torch.from_numpy(a["cloud"][s]),
            "pose": torch.from_numpy(a["poses"][s, c]),
            "scale": torch.tensor(float(a["scale"][s])),
            "label": torch.tensor(float(a["success"][s, c])),
        }


class ViewDataset(Dataset):
    """Evaluation items, one a shape with all its candidate slots (module docstring)."""

    def __init__(self, split: GraspViewSplit) -> None:
        self.split = split

    def __len__(self) -> int:
        return len(self.split)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        a = self.split.arrays
        item = {k: torch.from_numpy(np.asarray(a[k][i])) for k in ("cloud", *SLOT_KEYS)}
        item["scale"] = torch.tensor(float(a["scale"][i]))
        item["family"] = torch.tensor(int(a["family"][i]))
        item["index"] = torch.tensor(i)
        return item


class GraspViewData(PreparedDataModule):
    """What the procedural and the ACRONYM grasp datamodules share: splits of labelled views
    in zoo's cache, candidates to train on, shapes to evaluate, and the generated shapes a task
    may train on instead (:meth:`use_generated`)."""

    format_version = FORMAT_VERSION
    prepared_what = "grasp views"
    meta_lists = ("families",)
    stored_items = "views"
    item_word = "shape"
    settings: ViewSettings

    def __init__(self, batch_size: int, num_workers: int, seed: int) -> None:
        super().__init__(batch_size, num_workers, seed)
        self.splits: dict[str, GraspViewSplit] = {}
        self.meta: dict[str, Any] = {}
        #: the split the training items come from (``train``; a task may choose another)
        self.train_split = "train"
        #: the generated shapes' grids ``(M, R, R, R)`` once :meth:`use_generated` ran, and
        #: which of them the split ``generated`` holds (those that could be labelled)
        self.generated_grids: np.ndarray | None = None
        self.generated_shapes: np.ndarray | None = None

    def _split_of(self, split: str, arrays: dict[str, np.ndarray], count: int) -> Any:
        if set(arrays) != set(KEYS) or len(arrays["cloud"]) != count:
            return None
        return GraspViewSplit(arrays, self.meta["families"])

    @property
    def families(self) -> list[str]:
        self.setup()
        return list(self.meta["families"])

    def dataset(self, split: str) -> Dataset:
        if split == "train":
            return CandidateDataset(self._split(self.train_split))
        return ViewDataset(self._split(split))

    @property
    def eval_batch_size(self) -> int:
        """``batch_size // 8`` shapes (at least 1): each holds ``C`` candidates."""
        return max(1, self.batch_size // 8)

    def true_mesh(self, split: str, i: int) -> trimesh.Trimesh | None:
        """Shape ``i`` of ``split``'s true mesh, for pictures: a generated shape's from its grid,
        a built-in one's made again from its seed (``None`` where neither is at hand)."""
        if split == "generated" and self.generated_grids is not None:
            j = int(self.generated_shapes[i])  # the labelled shape's index among the generated
            return generated_mesh(self.generated_grids[j], j)
        specs = getattr(self, "_specs", None)
        return None if specs is None else specs()[split][i].mesh(self.config["margin"], False)

    def split(self, name: str) -> GraspViewSplit:
        """The arrays of split ``name``."""
        return self._split(name)

    def describe(self) -> dict[str, str]:
        self.setup()
        return {
            s: f"{len(v)} shapes, {int(v.arrays['mask'].sum())} candidates, "
            f"{v.arrays['success'][v.arrays['mask']].mean():.1%} succeed"
            for s, v in self.splits.items()
        }

    def use_generated(
        self,
        derived: DerivedData,
        generate: Callable[[], tuple[np.ndarray, np.ndarray, list[str]]],
        progress: bool = True,
    ) -> Path:
        """Train on generated shapes (the split ``generated``), labelled like the real ones.

        Two cache entries: the shapes, ``derived``'s entry (``generate()`` makes them when it
        is missing: grids ``(M, R, R, R)`` bool, classes ``(M,)`` and the class names; a stage
        of its own, its time logged), and their labelled views,
        ``grasp_views/<its key>-<this data's entry>``. Returns the second.
        """

        def fill_shapes(writer: CacheWriter) -> None:
            started = time.perf_counter()
            grids, labels, classes = generate()
            writer.write_arrays(
                "shapes.npz",
                {"grid": np.packbits(grids.reshape(len(grids), -1), axis=1), "label": labels},
            )
            writer.meta = {
                "counts": {"shapes": len(grids)},
                "classes": list(classes),
                "resolution": int(grids.shape[1]),
                "seconds": round(time.perf_counter() - started, 1),
            }
            log.info("generated %d shapes in %.0f s", len(grids), writer.meta["seconds"])

        def read_shapes(folder: CacheFolder) -> tuple[np.ndarray, np.ndarray, list[str]]:
            meta = folder.read_meta()
            folder.verify(meta)
            arrays = folder.read_arrays("shapes.npz")
            n, r = meta["counts"]["shapes"], int(meta["resolution"])
            if len(arrays.get("label", ())) != n or "grid" not in arrays:
                raise BrokenCacheError(folder.folder, f"shapes.npz does not hold {n} shapes")
            grids = np.unpackbits(arrays["grid"], axis=1)[:, : r**3].astype(bool)
            return grids.reshape(n, r, r, r), arrays["label"], list(meta["classes"])

        grids, labels, classes = derived.load(FORMAT_VERSION, fill_shapes, read_shapes)
        self.generated_grids = grids
        labelled = derived.beside("grasp_views", "the generated shapes' grasps")
        seed = int(self.config["seed"])

        def fill(writer: CacheWriter) -> None:
            jobs = [(g, i, self.settings, seed) for i, g in enumerate(grids)]
            results = list(self.prepare_map(
                _label_grid, jobs, "labelling grasps on generated shapes", "shape", progress
            ))  # fmt: skip
            dropped = {i: r for i, r in enumerate(results) if isinstance(r, str)}
            kept = [i for i in range(len(results)) if i not in dropped]
            if not kept:
                raise RecipeError(f"no generated shape could be labelled: {dropped[0]}")
            if dropped:
                log.warning(
                    "%d of %d generated shapes could not be labelled and are left out (the "
                    "first: %s)", len(dropped), len(results), next(iter(dropped.values())),
                )  # fmt: skip
            arrays = {k: np.stack([results[i][k] for i in kept]) for k in results[kept[0]]}
            names = self.families
            arrays["family"] = np.asarray(
                [names.index(classes[int(labels[i])]) for i in kept], dtype=np.int16
            )
            arrays["shape"] = np.asarray(kept, dtype=np.int32)
            writer.write_arrays("generated.npz", arrays)
            writer.meta = {
                "counts": {"generated": len(kept)},
                "key": derived.key(),
                "dropped": {str(i): why for i, why in dropped.items()},
            }

        def read(folder: CacheFolder) -> GraspViewSplit:
            meta = folder.read_meta()
            folder.verify(meta)
            arrays = folder.read_arrays("generated.npz")
            shape = arrays.pop("shape", None)
            if set(arrays) != set(KEYS) or len(arrays["cloud"]) != meta["counts"]["generated"]:
                raise BrokenCacheError(folder.folder, "generated.npz does not hold its shapes")
            self.generated_shapes = shape
            return GraspViewSplit(arrays, self.families)

        own = self.cache.folder.name
        self.splits["generated"] = labelled.load(FORMAT_VERSION, fill, read, own)
        self.train_split = "generated"
        return labelled.entry(FORMAT_VERSION, own).folder


@DATAMODULES.register("grasp_views")
class GraspViewDataModule(GraspViewData):
    """Grasp candidates on one view of each built-in shape (module docstring).

    Args:
        n_shapes: procedural shapes of the training families (train + val), as the voxel data's.
        val_fraction: share of them in val.
        families: procedural families (``zoo.geometry.FAMILIES``).
        heldout_family: family kept out of train, val and test (``null``: none).
        n_heldout: shapes of the held-out family, half in ood_val, half in ood_test.
        n_extra: more training-family shapes in the split ``extra`` (0: none).
        n_test: training-family shapes in the split ``test`` (``null``: as many as val; never
            fewer): val is the voxel data's, small; a larger test narrows the intervals.
        margin: free border between a shape's bounding box and the cube.
        cube_side_m: metres across the cube of a built-in shape; the gripper's scale is
            ``1 / cube_side_m`` cube units a metre.
        opening_m: the gripper's largest opening, metres (> 0).
        view_points: points of the seen cloud kept.
        view_resolution: pixels a side of the depth view.
        candidates: candidates a view at most.
        approaches: approach directions about each candidate's axis.
        mu: friction coefficient (candidates' cone and the force-closure test).
        epsilon_min: the Ferrari-Canny epsilon a success needs.
        seed: seed of the shapes, splits, cameras and candidates.
        batch_size: candidates a training batch (evaluation batches hold ``batch_size // 8``
            shapes, at least 1).
        num_workers: DataLoader worker processes.
        prepare_workers: processes that label shapes (``null``: one per core).
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "n_shapes=9",
        "n_heldout=2",
        "val_fraction=0.34",
        "n_extra=3",
        "n_test=3",
        "candidates=8",
        "view_points=96",
        "view_resolution=32",
        "batch_size=8",
    )

    #: 2: the ood_val and ood_test splits (before: the held-out family whole)
    generator_version = 2
    cache_name = "grasp_views"
    size_settings = "data.n_shapes, data.val_fraction, data.n_heldout"

    def __init__(
        self,
        n_shapes: int = 556,
        val_fraction: float = 0.1,
        families: tuple[str, ...] = FAMILIES,
        heldout_family: str | None = "composite",
        n_heldout: int = 100,
        n_extra: int = 500,
        n_test: int | None = 400,
        margin: float = 0.05,
        cube_side_m: float = BUILTIN_CUBE_SIDE_M,
        opening_m: float = 0.08,
        view_points: int = 1024,
        view_resolution: int = 96,
        candidates: int = 64,
        approaches: int = 4,
        mu: float = 0.5,
        epsilon_min: float = EPSILON_MIN,
        seed: int = 0,
        batch_size: int = 64,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        check_split_settings(families, heldout_family, True, val_fraction, n_shapes)
        if opening_m <= 0:
            raise RecipeError(f"data.opening_m must be > 0 (metres), got {opening_m}")
        if cube_side_m <= 0:
            raise RecipeError(f"data.cube_side_m must be > 0 (metres), got {cube_side_m}")
        check_test_size(n_test, val_count(n_shapes, val_fraction))
        if n_extra < 0 or candidates < 1 or view_points < 3:
            raise RecipeError("data.n_extra must be >= 0, candidates >= 1 and view_points >= 3")
        loader_only = ("batch_size", "num_workers", "prepare_workers")
        self.config = data_config(GraspViewDataModule, locals(), loader_only)
        self.config["families"] = list(families)
        self.settings = ViewSettings(
            view_points, view_resolution, candidates, approaches, mu, epsilon_min, opening_m,
            cube_side_m,
        )  # fmt: skip
        self.prepare_workers = prepare_workers

    def _specs(self) -> dict[str, list[ShapeSpec]]:
        c = self.config
        specs = procedural_specs(
            c["n_shapes"], c["families"], c["heldout_family"], c["n_heldout"],
            c["val_fraction"], c["seed"], test_splits=True, n_test=c["n_test"],
        )  # fmt: skip
        train_families = [f for f in c["families"] if f != c["heldout_family"]]
        specs["extra"] = [
            ShapeSpec(train_families[i % len(train_families)], (c["seed"], 4, i))
            for i in range(c["n_extra"])
        ]
        return specs

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        c = self.config
        specs = {k: v for k, v in self._specs().items() if v}
        families = sorted({s.family for split in specs.values() for s in split})
        jobs = [(spec, self.settings, c["margin"], False) for v in specs.values() for spec in v]
        log.info("data: labelling grasps on %d shapes into %s", len(jobs), self.cache.folder)
        records = self.prepare_map(_label_spec, jobs, "labelling grasps", "shape", progress)
        counts = {}
        for split, split_specs in specs.items():
            rows = [next(records) for _ in split_specs]
            arrays = {k: np.stack([r[k] for r in rows]) for k in rows[0]}
            arrays["family"] = np.asarray(
                [families.index(s.family) for s in split_specs], dtype=np.int16
            )
            writer.write_arrays(f"{split}.npz", arrays)
            counts[split] = len(split_specs)
        writer.meta = {"config": c, "families": families, "counts": counts}
