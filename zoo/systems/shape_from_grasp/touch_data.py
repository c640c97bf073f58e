"""Candidate touches of the training shapes: what ``zoo touches`` executes, made training data.

A flow model trained on unions of a shape's stored grasps (quality grasps, planned from the
shape) meets other touches in ``zoo touches``: fixed hand poses around the cube
(:func:`~zoo.systems.shape_from_grasp.active_touch.touch_candidates`), many of which close on a
corner of the shape or on nothing. :func:`candidate_touches` executes ``per_shape`` of those
candidates on every training shape (drawn without replacement from the shape's own seed), so
that training touch sets (``task.candidate_touches``) can unite them with the stored grasps.

They are made once and cached (``$ZOO_CACHE/touches/<key>``), the key the hash of the meshes,
the candidates and the settings: a few minutes for the main job's 1,800 training shapes on two
cores, then a second's read.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import trimesh
from tqdm.auto import tqdm

from zoo.data.cache import CacheFolder, CacheWriter, parallel_map
from zoo.geometry.occupancy import OccupancyOracle
from zoo.paths import cache_root
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp, execute_touch
from zoo.systems.shape_from_grasp.touches import TOUCH_KEYS

if TYPE_CHECKING:
    from zoo.systems.shape_from_grasp.active_touch import TouchCandidates

log = logging.getLogger("zoo")

#: the layout of a cached entry; another version is made again
FORMAT_VERSION = 1
#: the training split's arrays that hold its meshes
MESH_KEYS = ("mesh_vertices", "vertex_offsets", "mesh_faces", "face_offsets")
#: the arrays of a shape's candidate touches, ``(S, T, ...)``, as its grasps' (docs/DATA.md)
ARRAY_KEYS = ("grasp_mask", *TOUCH_KEYS)


def empty_touch() -> Grasp:
    """A touch that measured nothing (the hand could not close where it stopped)."""
    zeros = np.zeros((0, 3), np.float32)
    return Grasp(zeros, zeros, np.zeros(0, np.int8), np.zeros((4, 3), np.float32),
                 np.tile(np.eye(3, dtype=np.float32), (4, 1, 1)), np.eye(4, dtype=np.float32),
                 np.zeros(18, np.float32), 0.0)  # fmt: skip


class ShapeTouches:
    """The candidates' touches of one true shape, each executed once, when first asked for
    (every policy and the oracle of ``zoo touches`` ask for the same ones); a touch that could
    not close is one that measured nothing (:func:`empty_touch`)."""

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        candidates: TouchCandidates,
        max_contacts: int,
        free_points: int,
    ) -> None:
        self.mesh, self.oracle = mesh, OccupancyOracle(mesh)
        self.candidates = candidates
        self.max_contacts, self.free_points = max_contacts, free_points
        self._done: dict[int, Grasp] = {}

    def __getitem__(self, c: int) -> Grasp:
        if c not in self._done:
            cand = self.candidates
            grasp = execute_touch(self.mesh, self.oracle, cand.rotations[c], cand.positions[c],
                                  cand.joints, max_contacts=self.max_contacts,
                                  n_free=self.free_points)  # fmt: skip
            self._done[c] = grasp if grasp is not None else empty_touch()
        return self._done[c]


@functools.cache
def _candidates(n_directions: int, n_rolls: int):  # noqa: ANN202 - a worker's own copy
    from zoo.systems.shape_from_grasp.active_touch import touch_candidates

    return touch_candidates(n_directions, n_rolls)


def shape_touches(job: tuple) -> dict[str, np.ndarray]:
    """One shape's touches: ``job`` = (vertices, faces, candidate indices, n_directions,
    n_rolls, max_contacts, free_points), executed as ``zoo touches`` executes them
    (:class:`ShapeTouches`). Module-level, for worker processes."""
    from zoo.systems.shape_from_grasp.grasp_data import pad_grasps

    vertices, faces, chosen, n_directions, n_rolls, max_contacts, free_points = job
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    shape = ShapeTouches(mesh, _candidates(n_directions, n_rolls), max_contacts, free_points)
    touched = [shape[c] for c in chosen]
    padded = pad_grasps(touched, len(chosen), max_contacts, free_points)
    return {k: padded[k] for k in ARRAY_KEYS if k in padded}


def candidate_touches(
    meshes: Mapping[str, np.ndarray],
    per_shape: int,
    max_contacts: int,
    free_points: int,
    seed: int = 0,
    n_directions: int = 16,
    n_rolls: int = 4,
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """``per_shape`` candidate touches of every shape of ``meshes`` (:data:`MESH_KEYS`, a
    split's arrays), cached: ``grasp_mask (S, T)`` (every slot True) and the :data:`TOUCH_KEYS`
    arrays ``contacts (S, T, K, 3)``, ``normals``, ``contact_mask (S, T, K)``,
    ``free_points (S, T, F, 3)``, ``free_mask (S, T, F)`` (``F = free_points``; 0 leaves them
    out). Shape ``i`` takes the candidates that ``numpy.random.default_rng((seed, 24, i))``
    draws without replacement.

    Raises:
        KeyError: ``meshes`` lacks a mesh array.
        ValueError: ``per_shape`` is not within 1 and the number of candidates.
    """
    missing = [k for k in MESH_KEYS if k not in meshes]
    if missing:
        raise KeyError(f"candidate touches need the split's meshes; it has no {missing}")
    n_candidates = n_directions * n_rolls
    if not 1 <= per_shape <= n_candidates:
        raise ValueError(f"per_shape must be within 1 and {n_candidates}, got {per_shape}")
    settings = {"per_shape": per_shape, "max_contacts": max_contacts, "free_points": free_points,
                "seed": seed, "n_directions": n_directions, "n_rolls": n_rolls}  # fmt: skip
    cache = CacheFolder(cache_root("touches") / _key(meshes, settings), FORMAT_VERSION)

    def fill(writer: CacheWriter) -> None:
        v, vo, f, fo = (meshes[k] for k in MESH_KEYS)
        jobs = []
        for i in range(len(vo) - 1):
            chosen = np.random.default_rng((seed, 24, i)).choice(n_candidates, per_shape, False)
            jobs.append((v[vo[i] : vo[i + 1]], f[fo[i] : fo[i + 1]], chosen.tolist(),
                         n_directions, n_rolls, max_contacts, free_points))  # fmt: skip
        log.info("touches: executing %d candidate touches of %d shapes", per_shape, len(jobs))
        results = parallel_map(shape_touches, jobs, workers or os.cpu_count() or 1)
        shapes = list(tqdm(results, total=len(jobs), desc="candidate touches", unit="shape",
                           disable=not progress))  # fmt: skip
        writer.write_arrays("touches.npz", {k: np.stack([s[k] for s in shapes]) for k in shapes[0]})
        writer.meta = {"settings": settings, "shapes": len(jobs)}

    def read(folder: CacheFolder) -> dict[str, np.ndarray]:
        folder.verify(folder.read_meta())
        return folder.read_arrays("touches.npz")

    return cache.load(fill, read)


def _key(meshes: Mapping[str, np.ndarray], settings: dict) -> str:
    """The hash of the meshes' arrays and the settings: the entry's name."""
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for k in MESH_KEYS:
        digest.update(np.ascontiguousarray(meshes[k]).tobytes())
    return digest.hexdigest()[:12]
