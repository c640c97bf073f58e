"""Load a user's mesh file as a normalised watertight volume, or say clearly why not."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from zoo.geometry.shapes import normalize_mesh


class MeshError(ValueError):
    """A mesh file that cannot be used: missing, unreadable, empty or not watertight."""


def _open_edges(mesh: trimesh.Trimesh) -> int:
    """Number of edges not shared by exactly two faces (boundary or non-manifold edges)."""
    if len(mesh.faces) == 0:
        return 0
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return int(np.sum(counts != 2))


def _read(path: Path) -> trimesh.Trimesh:
    try:
        loaded = trimesh.load(path, process=True)
    except Exception as exc:  # trimesh raises many kinds for bad files
        raise MeshError(f"{path}: could not read the mesh ({type(exc).__name__}: {exc})") from exc
    if isinstance(loaded, trimesh.Scene):
        geometries = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        if not geometries:
            raise MeshError(f"{path}: the file holds no triangle mesh")
        loaded = trimesh.util.concatenate(geometries)
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(
            f"{path}: holds a {type(loaded).__name__}, not a triangle mesh; export faces"
        )
    if len(loaded.faces) == 0:
        raise MeshError(f"{path}: the mesh has no faces")
    # split vertices (per-face normals or uvs) would otherwise look like open edges
    loaded.merge_vertices(merge_tex=True, merge_norm=True)
    return loaded


def load_mesh(
    path: str | os.PathLike, repair: bool = False, margin: float = 0.05
) -> trimesh.Trimesh:
    """Load a trimesh-readable mesh file and normalise it into the cube [-0.5, 0.5]^3.

    Parameters
    ----------
    path : str or os.PathLike
        Any format trimesh reads (obj, ply, stl, off, glb, ...); a scene is concatenated with
        its transforms applied.
    repair : bool
        Try trimesh's hole filling and normal fixing on a mesh that is not watertight.
    margin : float
        Passed to :func:`~zoo.geometry.shapes.normalize_mesh`.

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward-oriented mesh centred at the origin, longest side ``1 - 2*margin``
        (whatever the scale and offset in the file).

    Raises
    ------
    MeshError
        When the file is missing or unreadable, or the mesh is not watertight (after repair).
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file; check the path")
    mesh = _read(path)
    if not mesh.is_watertight and repair:
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_normals(mesh)
        if not mesh.is_watertight:
            raise MeshError(
                f"{path}: mesh is still not watertight after trimesh's hole filling "
                f"({_open_edges(mesh)} open edges); repair it with Manifold first"
            )
    if not mesh.is_watertight:
        raise MeshError(
            f"{path}: mesh is not watertight ({_open_edges(mesh)} open edges); repair it "
            "(e.g. with Manifold) or set data.repair=true to try trimesh's hole filling"
        )
    if not mesh.is_volume:
        trimesh.repair.fix_normals(mesh)
    if not mesh.is_volume:
        raise MeshError(
            f"{path}: mesh is watertight but does not bound a volume (inconsistent winding or "
            "zero volume); repair it with Manifold first"
        )
    return normalize_mesh(mesh, margin)
