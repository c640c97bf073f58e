"""Preparing the grasp dataset: shapes, labelled query points, grids, surface samples, grasps.

The prepared dataset stands in for the paper's ShapeNet + DLR-Hand-II simulation (Sec. III-A).
It is written once per data section into zoo's cache (:mod:`zoo.data.cache`:
content-addressed, checksummed, atomic) under ``$ZOO_CACHE/data/<data-hash>/``: one
``<split>.npz`` per split (plain arrays, no pickles) and ``meta.json``, which adds to the cache's
own keys the ``counts`` of each split, the ``families`` and the ``settings``. A folder that fails
:func:`load_prepared`'s checks raises :class:`~zoo.data.cache.BrokenCacheError`, on which
``GraspDataModule.setup`` discards it and prepares it again.

Every shape's arrays are checked before they are stored: non-finite values or no surface
samples raise an error naming the shape (its family and seed, or its mesh file).

Arrays of a split with ``S`` shapes, ``P`` query points, ``R`` grid resolution, ``G`` grasps per
shape (``eval_grasps_per_shape`` in val and held-out, when set), at most ``K`` contacts and ``F``
free-space points per grasp:

==================  =======================  ===============================================
key                 shape, dtype             meaning
==================  =======================  ===============================================
points              (S, P, 3) float32        query points: uniform in the cube, then near
                                             the surface
occ                 (S, P) bool              occupancy of each query point
grid                (S, ceil(R^3/8)) uint8   packed occupancy grid, ``[x, y, z]`` C order
surface             (S, N, 3) float32        surface samples, for evaluation
surface_normals     (S, N, 3) float32        their outward normals
family              (S,) int16               index into ``meta.json``'s ``families``
contacts            (S, G, K, 3) float32     contact points, zero-padded
normals             (S, G, K, 3) float32     outward surface normals at the contacts
contact_mask        (S, G, K) bool           which contact slots are real
contact_finger      (S, G, K) int8           finger of each contact (-1 for padding)
fingertips          (S, G, 4, 3) float32     fingertip positions
fingertip_rot       (S, G, 4, 3, 3) float32  fingertip orientations (columns: axes)
base_pose           (S, G, 4, 4) float32     hand base transform, world <- hand
hand_config         (S, G, 18) float32       base position, rotation vector, 12 joints
quality             (S, G) float32           grasp quality score
grasp_mask          (S, G) bool              which grasp slots are real
free_points         (S, G, F, 3) float32     points the closing fingers swept through
                                             without touching (``free_points`` > 0 only)
free_mask           (S, G, F) bool           which free-point slots are real
mesh_vertices       (V, 3) float32           all meshes' vertices, concatenated
mesh_faces          (F, 3) int32             all meshes' faces, indices local to each mesh
vertex_offsets      (S + 1,) int64           shape i's vertices are
                                             ``mesh_vertices[vertex_offsets[i]:...[i+1]]``
face_offsets        (S + 1,) int64           likewise for faces
==================  =======================  ===============================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from tqdm.auto import tqdm

from zoo.data.cache import BrokenCacheError, CacheFolder, CacheWriter, parallel_map
from zoo.data.shape_specs import ShapeSpec
from zoo.errors import UsageError, ZooError
from zoo.geometry.mesh_io import MeshError
from zoo.geometry.occupancy import (
    OccupancyOracle,
    occupancy_grid,
    sample_query_points,
    sample_surface,
)
from zoo.moved import moved_name
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp, simulate_grasps

FINGERS = 4
FORMAT_VERSION = 2  # 2: meta.json's "files" holds each file's size and sha256

__all__ = ["BrokenCacheError", "load_prepared", "read_prepared", "write_dataset"]


@dataclass(frozen=True)
class PrepareSettings:
    """What determines the arrays of one shape (the data node, less the split sizes)."""

    n_uniform: int
    n_surface: int
    surface_std: float
    grid_resolution: int
    n_surface_samples: int
    grasps_per_shape: int
    max_contacts: int
    min_quality: float | None
    margin: float
    surface_sampler: str = "uniform"
    sharp_angle: float = 30.0
    free_points: int = 0
    eval_grasps_per_shape: int | None = None

    def for_split(self, split: str) -> PrepareSettings:
        """The settings of ``split``'s shapes: every split but train gets
        ``eval_grasps_per_shape`` grasps when it is set."""
        if split == "train" or self.eval_grasps_per_shape is None:
            return self
        return replace(self, grasps_per_shape=self.eval_grasps_per_shape)


def prepare_shape(
    mesh: trimesh.Trimesh, rng: np.random.Generator, s: PrepareSettings
) -> dict[str, Any]:
    """All arrays of one shape (see the module docstring), grasps padded to ``G`` and ``K``."""
    oracle = OccupancyOracle(mesh)
    points, occ = sample_query_points(
        oracle, mesh, rng, s.n_uniform, s.n_surface, s.surface_std, s.surface_sampler, s.sharp_angle
    )
    grid = occupancy_grid(oracle, s.grid_resolution)
    surface, surface_normals = sample_surface(mesh, rng, s.n_surface_samples)
    kwargs = {} if s.min_quality is None else {"min_quality": s.min_quality}
    grasps = simulate_grasps(
        mesh, oracle, rng, s.grasps_per_shape, max_contacts=s.max_contacts,
        max_tries=max(96, 24 * s.grasps_per_shape), n_free=s.free_points, **kwargs,
    )  # fmt: skip
    record = {
        "points": points.astype(np.float32),
        "occ": occ.astype(bool),
        "grid": np.packbits(grid.reshape(-1)),
        "surface": surface.astype(np.float32),
        "surface_normals": surface_normals.astype(np.float32),
        "mesh_vertices": np.asarray(mesh.vertices, dtype=np.float32),
        "mesh_faces": np.asarray(mesh.faces, dtype=np.int32),
    }
    record.update(pad_grasps(grasps, s.grasps_per_shape, s.max_contacts, s.free_points))
    return record


def pad_grasps(
    grasps: Sequence[Grasp], n_grasps: int, max_contacts: int, free_points: int = 0
) -> dict[str, np.ndarray]:
    """Grasps as fixed-size arrays ``(G, ...)`` with masks for missing grasps, contacts and
    (``free_points`` > 0) free-space points."""
    G, K, F = n_grasps, max_contacts, free_points
    out = {
        "contacts": np.zeros((G, K, 3), np.float32),
        "normals": np.zeros((G, K, 3), np.float32),
        "contact_mask": np.zeros((G, K), bool),
        "contact_finger": np.full((G, K), -1, np.int8),
        "fingertips": np.zeros((G, FINGERS, 3), np.float32),
        "fingertip_rot": np.tile(np.eye(3, dtype=np.float32), (G, FINGERS, 1, 1)),
        "base_pose": np.tile(np.eye(4, dtype=np.float32), (G, 1, 1)),
        "hand_config": np.zeros((G, 18), np.float32),
        "quality": np.zeros(G, np.float32),
        "grasp_mask": np.zeros(G, bool),
    }
    if F > 0:
        out["free_points"] = np.zeros((G, F, 3), np.float32)
        out["free_mask"] = np.zeros((G, F), bool)
    for g, grasp in enumerate(grasps[:G]):
        k = min(len(grasp.contacts), K)
        out["contacts"][g, :k] = grasp.contacts[:k]
        out["normals"][g, :k] = grasp.normals[:k]
        out["contact_mask"][g, :k] = True
        out["contact_finger"][g, :k] = grasp.contact_finger[:k]
        out["fingertips"][g] = grasp.fingertip_pos
        out["fingertip_rot"][g] = grasp.fingertip_rot
        out["base_pose"][g] = grasp.base_pose
        out["hand_config"][g] = grasp.hand_config
        out["quality"][g] = grasp.quality
        out["grasp_mask"][g] = True
        if F > 0:
            f = min(len(grasp.free_points), F)
            out["free_points"][g, :f] = grasp.free_points[:f]
            out["free_mask"][g, :f] = True
    return out


def shape_problem(record: dict[str, Any]) -> str | None:
    """What makes one shape's arrays unfit to store (``None`` when they are fine): no surface
    samples, or NaN or infinite values in any float array (query points, surface samples,
    contacts, normals, hand poses, mesh vertices)."""
    if len(record["surface"]) == 0:
        return "no surface samples (data.n_surface_samples must be at least 1)"
    for key, value in record.items():
        if np.issubdtype(value.dtype, np.floating):
            bad = int(np.size(value) - np.count_nonzero(np.isfinite(value)))
            if bad:
                return f"{key!r} has {bad} NaN or infinite values"
    return None


def check_shape(record: dict[str, Any], spec: ShapeSpec) -> None:
    """Raise unless ``record`` (one shape's arrays) is fit to store; the error names the shape.

    Raises:
        UsageError: the shape comes from the user's mesh file, or has no surface samples.
        ZooError: a procedural shape has non-finite arrays (a bug of the generators).
    """
    problem = shape_problem(record)
    if problem is None:
        return
    if spec.path is not None or problem.startswith("no surface"):
        raise UsageError(f"{spec.label}: {problem}; fix the file or the data settings")
    raise ZooError(
        f"{spec.label}: {problem}; a bug in zoo.geometry: report the family and seed, or set "
        "another data.seed"
    )


def stack_records(
    records: Sequence[dict[str, Any]], family_ids: Sequence[int]
) -> dict[str, np.ndarray]:
    """Stack per-shape records into a split's arrays, concatenating the meshes."""
    mesh_keys = ("mesh_vertices", "mesh_faces")
    out = {k: np.stack([r[k] for r in records]) for k in records[0] if k not in mesh_keys}
    for key, offsets in (("mesh_vertices", "vertex_offsets"), ("mesh_faces", "face_offsets")):
        out[key] = np.concatenate([r[key] for r in records])
        out[offsets] = np.concatenate([[0], np.cumsum([len(r[key]) for r in records])]).astype(
            np.int64
        )
    out["family"] = np.asarray(family_ids, dtype=np.int16)
    return out


def write_dataset(
    writer: CacheWriter,
    specs: dict[str, list[ShapeSpec]],
    settings: PrepareSettings,
    repair: bool,
    meta: dict[str, Any],
    progress: bool = True,
    workers: int = 1,
) -> None:
    """Prepare every split's shapes and write them, one ``<split>.npz`` each, with ``writer``
    (``with CacheFolder(folder, FORMAT_VERSION).writing() as writer: ...`` writes a folder
    atomically).

    ``workers`` processes share the shapes (from ``POOL_MIN_JOBS`` shapes on); each shape's
    random numbers derive from its own seed, so the arrays are the same for any number of
    workers. Each shape's arrays are checked (:func:`check_shape`) before they are stored;
    ``meta.json`` gets ``meta`` with the ``families`` and each split's ``counts``.

    Raises:
        UsageError: a user's mesh cannot be used, or a shape has no surface samples (the
            message names the file or shape).
        ZooError: a procedural shape has NaN or infinite arrays (named by family and seed).
    """
    families = sorted({s.family for split in specs.values() for s in split})
    counts: dict[str, int] = {}
    jobs = [
        (spec, settings.for_split(split), repair)
        for split, split_specs in specs.items()
        for spec in split_specs
    ]
    bar = tqdm(
        parallel_map(_prepare_job, jobs, workers),
        total=len(jobs),
        desc="preparing shapes",
        unit="shape",
        disable=not progress,
    )
    with bar:
        records = iter(bar)
        for split, split_specs in specs.items():
            if not split_specs:
                continue
            split_records = [next(records) for _ in split_specs]
            arrays = stack_records(split_records, [families.index(s.family) for s in split_specs])
            writer.write_arrays(f"{split}.npz", arrays)
            counts[split] = len(split_records)
    writer.meta = {**meta, "families": families, "counts": counts}


def _prepare_job(job: tuple[ShapeSpec, PrepareSettings, bool]) -> dict[str, Any]:
    spec, settings, repair = job
    try:
        mesh = spec.mesh(settings.margin, repair)
    except MeshError as exc:
        raise UsageError(str(exc)) from exc
    record = prepare_shape(mesh, np.random.default_rng((*spec.seed, 7)), settings)
    check_shape(record, spec)
    return record


class PreparedSplit:
    """One split of a prepared dataset, held in memory.

    Attributes:
        arrays: the split's arrays (see the module docstring).
        families: family names; ``arrays["family"]`` indexes them.
        grid_resolution: ``R`` of the packed grids.
    """

    def __init__(
        self, arrays: dict[str, np.ndarray], families: list[str], grid_resolution: int
    ) -> None:
        self.arrays = arrays
        self.families = families
        self.grid_resolution = grid_resolution

    def __len__(self) -> int:
        return len(self.arrays["points"])

    def grid(self, i: int) -> np.ndarray:
        """Occupancy grid of shape ``i``, ``(R, R, R)`` bool indexed ``[x, y, z]``."""
        r = self.grid_resolution
        return np.unpackbits(self.arrays["grid"][i], count=r**3).reshape(r, r, r).astype(bool)

    def mesh(self, i: int) -> trimesh.Trimesh:
        """The watertight mesh of shape ``i`` (normalised into the cube)."""
        a = self.arrays
        v = a["mesh_vertices"][a["vertex_offsets"][i] : a["vertex_offsets"][i + 1]]
        f = a["mesh_faces"][a["face_offsets"][i] : a["face_offsets"][i + 1]]
        return trimesh.Trimesh(v, f, process=False)

    def grasp(self, i: int, g: int) -> Grasp | None:
        """Grasp ``g`` of shape ``i``, or ``None`` for a missing grasp slot."""
        a = self.arrays
        if not a["grasp_mask"][i, g]:
            return None
        m = a["contact_mask"][i, g]
        free = np.zeros((0, 3), np.float32)
        if "free_points" in a:
            free = a["free_points"][i, g][a["free_mask"][i, g]]
        return Grasp(
            contacts=a["contacts"][i, g][m],
            normals=a["normals"][i, g][m],
            contact_finger=a["contact_finger"][i, g][m],
            fingertip_pos=a["fingertips"][i, g],
            fingertip_rot=a["fingertip_rot"][i, g],
            base_pose=a["base_pose"][i, g],
            hand_config=a["hand_config"][i, g],
            quality=float(a["quality"][i, g]),
            free_points=free,
        )


def read_meta(cache: CacheFolder) -> dict[str, Any]:
    """A prepared dataset's ``meta.json``, checked for the keys that loading needs.

    Raises:
        BrokenCacheError: missing or unparseable, of another format, or lacking keys.
    """
    meta = cache.read_meta()
    missing = [k for k in ("counts", "families", "settings") if k not in meta]
    if missing:
        raise BrokenCacheError(cache.folder, f"meta.json lacks {', '.join(missing)}")
    if not all(isinstance(meta[k], dict) for k in ("counts", "settings")):
        raise BrokenCacheError(cache.folder, "meta.json's counts or settings is not an object")
    for split in meta["counts"]:
        if f"{split}.npz" not in meta["files"]:
            raise BrokenCacheError(cache.folder, f"meta.json has no checksum of {split}.npz")
    return meta


def _read_split(cache: CacheFolder, split: str, meta: dict[str, Any]) -> PreparedSplit:
    arrays = cache.read_arrays(f"{split}.npz")
    try:
        split_data = PreparedSplit(arrays, meta["families"], meta["settings"]["grid_resolution"])
        count = len(split_data)
    except KeyError as exc:
        raise BrokenCacheError(cache.folder, f"{split}.npz is unreadable: {exc}") from exc
    if count != meta["counts"][split]:
        raise BrokenCacheError(
            cache.folder,
            f"{split}.npz holds {count} shapes, meta.json says {meta['counts'][split]}",
        )
    return split_data


def read_prepared(cache: CacheFolder) -> tuple[dict[str, PreparedSplit], dict[str, Any]]:
    """Read a prepared dataset, checked against its checksums: splits by name (empty splits
    left out) and its meta.

    Raises:
        BrokenCacheError: the folder does not match its ``meta.json`` (see :func:`read_meta`,
            :meth:`~zoo.data.cache.CacheFolder.verify`); prepare it again.
    """
    meta = read_meta(cache)
    cache.verify(meta)
    return {split: _read_split(cache, split, meta) for split in meta["counts"]}, meta


def load_prepared(folder: Path) -> tuple[dict[str, PreparedSplit], dict[str, Any]]:
    """:func:`read_prepared` of the prepared dataset folder ``folder``."""
    return read_prepared(CacheFolder(folder, FORMAT_VERSION))


def __getattr__(name: str) -> Any:  # the shape specs, which lived here before zoo 0.2.0
    return moved_name(__name__, name)
