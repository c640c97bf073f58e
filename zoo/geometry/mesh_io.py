"""Load a user's mesh file as a normalised watertight volume, or say clearly why not."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from zoo.errors import UsageError
from zoo.geometry.shapes import normalize_mesh

#: the mesh file formats that zoo writes (``zoo sample --format``)
MESH_FORMATS = ("ply", "obj")


class MeshError(UsageError, ValueError):
    """A mesh file that cannot be used: missing, unreadable, empty, with NaN or infinite
    coordinates, degenerate (no surface area) or not watertight; the message names the file."""


def _open_edges(mesh: trimesh.Trimesh) -> int:
    """Number of edges not shared by exactly two faces (boundary or non-manifold edges)."""
    if len(mesh.faces) == 0:
        return 0
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return int(np.sum(counts != 2))


def _read(path: Path) -> trimesh.Trimesh:
    """The file's triangles, unprocessed (trimesh's processing silently drops NaN vertices)."""
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many kinds for bad files
        raise MeshError(f"{path}: could not read the mesh ({type(exc).__name__}: {exc})") from exc
    if isinstance(loaded, trimesh.Scene):
        geometries = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        if not geometries:
            raise MeshError(
                f"{path}: the mesh is empty (the file holds no triangles); export the object "
                "with its vertices and faces"
            )
        loaded = trimesh.util.concatenate(geometries)
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(
            f"{path}: holds a {type(loaded).__name__}, not a triangle mesh; export faces"
        )
    return loaded


def _check_raw(path: Path, mesh: trimesh.Trimesh) -> None:
    """Refuse an empty mesh or one with NaN or infinite vertex coordinates."""
    if len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise MeshError(
            f"{path}: the mesh is empty ({len(mesh.vertices)} vertices, {len(mesh.faces)} "
            "faces); export the object with its vertices and faces"
        )
    bad = int(np.sum(~np.isfinite(np.asarray(mesh.vertices)).all(axis=1)))
    if bad:
        raise MeshError(
            f"{path}: {bad} of {len(mesh.vertices)} vertices have NaN or infinite coordinates; "
            "fix or remove them in the file"
        )


def _check_area(path: Path, mesh: trimesh.Trimesh) -> None:
    """Refuse a mesh whose surface has (next to) zero area for its size: nothing to sample."""
    size = float(np.max(mesh.extents))
    if not mesh.area > 1e-12 * size**2:
        raise MeshError(
            f"{path}: the mesh is degenerate (surface area {mesh.area:.3g}, bounding box "
            f"{size:.3g}): its faces have no area; export the real surface"
        )


def _clean(path: Path) -> trimesh.Trimesh:
    """Read, check and process the file's mesh (merged vertices, degenerate parts checked)."""
    mesh = _read(path)
    _check_raw(path, mesh)
    mesh.process()
    # split vertices (per-face normals or uvs) would otherwise look like open edges
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    _check_area(path, mesh)
    return mesh


def load_mesh(
    path: str | os.PathLike, repair: bool = False, margin: float | None = 0.05
) -> trimesh.Trimesh:
    """Load a trimesh-readable mesh file and normalise it into the cube [-0.5, 0.5]^3.

    Parameters
    ----------
    path : str or os.PathLike
        Any format trimesh reads (obj, ply, stl, off, glb, ...); a scene is concatenated with
        its transforms applied.
    repair : bool
        Try trimesh's hole filling and normal fixing on a mesh that is not watertight.
    margin : float or None
        Passed to :func:`~zoo.geometry.shapes.normalize_mesh`; ``None`` keeps the file's frame
        and units (checked, not normalised).

    Returns
    -------
    trimesh.Trimesh
        Watertight, outward-oriented mesh centred at the origin, longest side ``1 - 2*margin``
        (whatever the scale and offset in the file).

    Raises
    ------
    MeshError
        When the file is missing or unreadable, the mesh is empty, has NaN or infinite vertex
        coordinates or no surface area, or is not watertight (after repair).
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file; check the path")
    mesh = require_volume(_clean(path), str(path), repair)
    return mesh if margin is None else normalize_mesh(mesh, margin)


def require_volume(mesh: trimesh.Trimesh, label: str, repair: bool = False) -> trimesh.Trimesh:
    """``mesh`` itself, checked to be watertight and to bound a volume: what occupancy queries
    and force closure need. Its winding is fixed in place when only that is wrong; with
    ``repair``, trimesh's hole filling is tried first.

    Raises:
        MeshError: in one line naming ``label`` (a file, a shape), when it is not watertight or
            bounds no volume.
    """
    if not mesh.is_watertight and repair:
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_normals(mesh)
        if not mesh.is_watertight:
            raise MeshError(
                f"{label}: mesh is still not watertight after trimesh's hole filling "
                f"({_open_edges(mesh)} open edges); repair it with Manifold first"
            )
    if not mesh.is_watertight:
        raise MeshError(
            f"{label}: mesh is not watertight ({_open_edges(mesh)} open edges); repair it "
            "(e.g. with Manifold) or set data.repair=true to try trimesh's hole filling"
        )
    if not mesh.is_volume:
        trimesh.repair.fix_normals(mesh)
    if not mesh.is_volume:
        raise MeshError(
            f"{label}: mesh is watertight but does not bound a volume (inconsistent winding or "
            "zero volume); repair it with Manifold first"
        )
    return mesh
