"""ACRONYM's grasps (Eppner et al. 2021), read from its h5 files, ``datamodule/acronym``.

An ACRONYM file ``<Category>_<id>_<scale>.h5`` holds, for one ShapeNet mesh:

====================================  =========  =============================================
key                                   shape      meaning
====================================  =========  =============================================
grasps/transforms                     (G, 4, 4)  Franka hand poses, hand -> mesh, metres
grasps/qualities/flex/object_in_gripper (G,)     1 where the object stayed in the gripper
object/file                           ()         the mesh file, relative to the dataset root
object/scale                          ()         the factor from the mesh file's units to metres
====================================  =========  =============================================

:func:`read_acronym` reads one file (an error names a missing key); :func:`normalize_acronym`
scales the mesh into metres, then centres it and scales it into zoo's cube like every mesh
(:func:`~zoo.geometry.shapes.normalize_mesh`), and moves the grasps with it: their rotations are
kept, their translations take the same shift and factor, and the gripper is scaled by the same
factor (it becomes the object's ``scale``, cube units a metre). The hand frame is the
Franka's, as zoo's gripper's (:mod:`zoo.systems.pregrasp.gripper`), so the poses need no other
change.

The datamodule labels each object like the procedural one (:mod:`zoo.systems.pregrasp.datamodule`):
one depth view, and as candidates up to ``candidates`` of the file's grasps (drawn at random,
half of them successes where there are enough), labelled by ACRONYM's simulation
(``label: flex``) or by zoo's force closure on the mesh (``label: force_closure``).
"""

from __future__ import annotations

import glob
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from zoo.data.cache import CacheWriter
from zoo.data.shape_specs import mesh_file_specs
from zoo.errors import RecipeError, UsageError
from zoo.geometry.mesh_io import MeshError, load_mesh
from zoo.geometry.shapes import normalization
from zoo.registry import DATAMODULES
from zoo.systems.pregrasp.datamodule import GraspViewData, ViewSettings, label_view
from zoo.systems.pregrasp.grasp_quality import EPSILON_MIN

#: the keys an ACRONYM file must hold
ACRONYM_KEYS = (
    "grasps/transforms",
    "grasps/qualities/flex/object_in_gripper",
    "object/file",
    "object/scale",
)


@dataclass(frozen=True)
class AcronymGrasps:
    """One ACRONYM file's content.

    Attributes:
        transforms: ``(G, 4, 4)`` hand poses in the mesh's frame, metres.
        success: ``(G,)`` bool, ACRONYM's flex simulation outcome.
        mesh_file: the mesh's path relative to the dataset root.
        scale: the mesh file's units to metres.
        category: the file name's first part (``Mug`` of ``Mug_<id>_<scale>.h5``).
    """

    transforms: np.ndarray
    success: np.ndarray
    mesh_file: str
    scale: float
    category: str


def read_acronym(path: str | os.PathLike) -> AcronymGrasps:
    """Read an ACRONYM grasp file.

    Raises:
        UsageError: the file is missing, is not h5, lacks one of :data:`ACRONYM_KEYS` (the
            error names it) or holds transforms that are not ``(G, 4, 4)``.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such ACRONYM file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise UsageError(f"{path}: not an h5 file ({exc})") from exc
    with f:
        for key in ACRONYM_KEYS:
            if key not in f:
                raise UsageError(f"{path}: not an ACRONYM grasp file, it lacks the key {key!r}")
        transforms = np.asarray(f["grasps/transforms"], dtype=np.float64)
        success = np.asarray(f["grasps/qualities/flex/object_in_gripper"]).astype(bool)
        mesh_file = f["object/file"][()]
        scale = float(np.asarray(f["object/scale"][()]))
    if transforms.ndim != 3 or transforms.shape[1:] != (4, 4) or len(success) != len(transforms):
        raise UsageError(
            f"{path}: grasps/transforms must be (G, 4, 4) with one quality each, got "
            f"{transforms.shape} and {success.shape}"
        )
    if isinstance(mesh_file, bytes):
        mesh_file = mesh_file.decode()
    return AcronymGrasps(transforms, success, str(mesh_file), scale, acronym_category(path))


def acronym_category(path: Path) -> str:
    """An ACRONYM file's category: ``Mug`` of ``Mug_<id>_<scale>.h5``."""
    return path.name.split("_")[0]


def normalize_acronym(
    grasps: AcronymGrasps, root: str | os.PathLike, margin: float = 0.05, repair: bool = False
) -> tuple[trimesh.Trimesh, np.ndarray, float]:
    """The object's mesh in zoo's cube, its grasps moved with it ``(G, 4, 4)``, and the gripper's
    scale (cube units a metre) (module docstring)."""
    path = Path(root) / grasps.mesh_file
    metres = load_mesh(path, repair=repair, margin=None)  # the file's frame, not normalised
    metres.apply_scale(grasps.scale)
    centre, factor = normalization(metres, margin)
    mesh = metres.copy()
    mesh.apply_translation(-centre)
    mesh.apply_scale(factor)
    poses = grasps.transforms.copy()
    poses[:, :3, 3] = (poses[:, :3, 3] - centre) * factor
    return mesh, poses, factor


def _label_file(job: tuple[str, str, ViewSettings, float, bool, str, int]) -> dict[str, np.ndarray]:
    """A worker's job: one ACRONYM file labelled (module docstring)."""
    path, root, settings, margin, repair, label, seed = job
    grasps = read_acronym(path)
    try:
        mesh, poses, scale = normalize_acronym(grasps, root, margin, repair)
    except MeshError as exc:
        raise UsageError(str(exc)) from exc
    rng = np.random.default_rng((seed, 6, zlib.crc32(Path(path).name.encode())))
    pick = _balanced_pick(grasps.success, settings.candidates, rng)
    given = grasps.success[pick] if label == "flex" else None
    return label_view(mesh, scale, rng, settings, path, poses=poses[pick], success=given)


def _balanced_pick(success: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``n`` indices, half of them successes where there are enough, in a random order
    (the slots' order must not say which succeed)."""
    good, bad = np.flatnonzero(success), np.flatnonzero(~success)
    n_good = min(len(good), max(n // 2, n - len(bad)))
    n_bad = min(len(bad), n - n_good)
    picked = np.concatenate([rng.permutation(good)[:n_good], rng.permutation(bad)[:n_bad]])
    return rng.permutation(picked)


@DATAMODULES.register("acronym")
class AcronymDataModule(GraspViewData):
    """ACRONYM objects and grasps as grasp views (module docstring).

    Args:
        files: glob of ACRONYM h5 files (``grasps/*.h5``).
        mesh_root: the folder that ``object/file`` is relative to.
        val_fraction: share of the objects outside ``heldout_family`` in val.
        n_test: objects outside ``heldout_family`` in test (``null``: as many as val; never
            fewer), from the same seeded permutation.
        heldout_family: category kept out of training, its objects halved into ood_val and
            ood_test (``null``: none).
        label: ``flex`` (ACRONYM's simulation) or ``force_closure`` (zoo's test on the mesh).
        repair: try trimesh's hole filling on meshes that are not watertight.
        margin, opening_m, view_points, view_resolution, candidates, mu, epsilon_min, seed,
        batch_size, num_workers, prepare_workers: as ``datamodule/grasp_views``.
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "candidates=4",
        "view_points=64",
        "view_resolution=24",
        "batch_size=4",
        "val_fraction=0.34",
    )

    #: 2: the test, ood_val and ood_test splits (before: val and the held-out category whole)
    generator_version = 2
    cache_name = "acronym"
    size_settings = "data.files, data.val_fraction"

    def __init__(
        self,
        files: str,
        mesh_root: str,
        val_fraction: float = 0.1,
        n_test: int | None = None,
        heldout_family: str | None = None,
        label: str = "flex",
        repair: bool = False,
        margin: float = 0.05,
        opening_m: float = 0.08,
        view_points: int = 1024,
        view_resolution: int = 96,
        candidates: int = 64,
        mu: float = 0.5,
        epsilon_min: float = EPSILON_MIN,
        seed: int = 0,
        batch_size: int = 64,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        if label not in ("flex", "force_closure"):
            raise RecipeError(f"data.label must be flex or force_closure, got {label!r}")
        if opening_m <= 0:
            raise RecipeError(f"data.opening_m must be > 0 (metres), got {opening_m}")
        if not 0 < val_fraction < 1:
            raise RecipeError(f"data.val_fraction must lie in (0, 1), got {val_fraction}")
        from zoo.data.split_data import data_config

        self.config = data_config(
            AcronymDataModule, locals(), ("batch_size", "num_workers", "prepare_workers")
        )
        self.settings = ViewSettings(
            view_points, view_resolution, candidates, 1, mu, epsilon_min, opening_m
        )
        self.prepare_workers = prepare_workers

    def cache_extra(self) -> dict[str, object]:
        """The files' names, sizes and times: other files are other data."""
        paths = self._paths()
        return {"files": [(p, os.path.getsize(p), int(os.path.getmtime(p))) for p in paths]}

    def _paths(self) -> list[str]:
        paths = sorted(glob.glob(os.path.expanduser(self.config["files"]), recursive=True))
        if not paths:
            raise UsageError(
                f"data.files={self.config['files']!r} matches no file; give a glob of ACRONYM "
                "h5 files such as 'grasps/*.h5'"
            )
        return paths

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        c = self.config
        specs = mesh_file_specs(
            c["files"], c["heldout_family"], c["val_fraction"], c["seed"], "files",
            "grasps/*.h5", acronym_category, test_splits=True, n_test=c["n_test"],
        )  # fmt: skip
        splits = {split: [spec.path for spec in v] for split, v in specs.items()}
        families = sorted({spec.family for v in specs.values() for spec in v})
        counts = {}
        for split, files in splits.items():
            if not files:
                continue
            jobs = [
                (p, c["mesh_root"], self.settings, c["margin"], c["repair"], c["label"], c["seed"])
                for p in files
            ]
            rows = list(
                self.prepare_map(_label_file, jobs, f"labelling {split}", "object", progress)
            )
            arrays = {k: np.stack([r[k] for r in rows]) for k in rows[0]}
            arrays["family"] = np.asarray(
                [families.index(acronym_category(Path(p))) for p in files], dtype=np.int16
            )
            writer.write_arrays(f"{split}.npz", arrays)
            counts[split] = len(files)
        writer.meta = {"config": c, "families": families, "counts": counts}
