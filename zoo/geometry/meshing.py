"""Meshes from occupancy grids (scikit-image's marching cubes) and surface samples of them."""

from __future__ import annotations

import numpy as np
import trimesh
from skimage.measure import marching_cubes


def grid_to_mesh(probs: np.ndarray, level: float = 0.5) -> trimesh.Trimesh | None:
    """The ``level`` iso-surface of an occupancy grid, in cube coordinates.

    Args:
        probs: ``(R, R, R)`` occupancy probabilities (or bools) indexed ``[x, y, z]`` at the
            voxel centres of the cube [-0.5, 0.5]^3.
        level: iso-level.

    Returns:
        A closed mesh (the grid is padded with empty voxels so that shapes touching the border
        are closed), or ``None`` when no voxel reaches ``level``.
    """
    grid = np.asarray(probs, dtype=np.float32)
    if grid.ndim != 3 or len(set(grid.shape)) != 1:
        raise ValueError(f"expected a cubic grid (R, R, R), got shape {grid.shape}")
    if not (grid >= level).any():
        return None
    resolution = grid.shape[0]
    padded = np.pad(grid, 1, constant_values=0.0)
    verts, faces, _, _ = marching_cubes(padded, level=level)
    verts = (verts - 1 + 0.5) / resolution - 0.5
    return trimesh.Trimesh(verts, faces[:, ::-1], process=False)


def sample_mesh_surface(mesh: trimesh.Trimesh | None, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points ``(n, 3)`` uniformly on the surface; the cube's centre for no mesh (so
    that an empty estimate still has a well-defined, large Chamfer distance)."""
    if mesh is None or len(mesh.faces) == 0:
        return np.zeros((1, 3), dtype=np.float32)
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return points.astype(np.float32)


def grid_surface_points(probs: np.ndarray, n: int, seed: int = 0, level: float = 0.5) -> np.ndarray:
    """``n`` points ``(n, 3)`` on the ``level`` iso-surface of an occupancy grid (marching cubes,
    then uniform samples of the mesh seeded by ``seed``); ``n`` copies of the cube's centre
    for an empty grid, so that every cloud of a set has ``n`` points."""
    points = sample_mesh_surface(grid_to_mesh(probs, level), n, seed)
    if len(points) != n:
        points = np.resize(points, (n, 3))
    return points.astype(np.float32)
