"""Occupancy labels and ray casts for a watertight mesh, and the paper's query-point sampling.

The oracle wraps open3d's ``RaycastingScene`` (about 8 M occupancy labels a second on two
cores, against 5-10x slower for trimesh with embree and ~1000x without).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import trimesh

from zoo.geometry.sharp_edges import sample_sharp_edges


class OccupancyOracle:
    """Inside/outside and ray queries for one watertight mesh.

    Backed by ``open3d.t.geometry.RaycastingScene``; the mesh must be watertight and wound
    outward (``mesh.is_volume``), as :func:`~zoo.geometry.shapes.make_shape` and
    :func:`~zoo.geometry.mesh_io.load_mesh` guarantee.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight mesh with outward face normals.
    nsamples : int
        Odd number of rays per point for ``compute_occupancy``'s majority vote; 3 guards
        against rays that graze an edge or vertex (of an axis-aligned box, say).
    """

    def __init__(self, mesh: trimesh.Trimesh, nsamples: int = 3) -> None:
        import open3d as o3d  # imported here: heavy, and only needed once an oracle exists

        if nsamples < 1 or nsamples % 2 == 0:
            raise ValueError(f"nsamples must be a positive odd number, got {nsamples}")
        if len(mesh.faces) == 0:
            raise ValueError("the mesh has no faces; an occupancy oracle needs a closed surface")
        self._o3d = o3d
        self.nsamples = nsamples
        self.face_normals = np.asarray(mesh.face_normals, dtype=np.float64)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(
            o3d.core.Tensor(np.ascontiguousarray(mesh.vertices, dtype=np.float32)),
            o3d.core.Tensor(np.ascontiguousarray(mesh.faces, dtype=np.uint32)),
        )

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies inside the mesh.

        Parameters
        ----------
        points : numpy.ndarray
            Shape (N, 3), any float dtype.

        Returns
        -------
        numpy.ndarray
            Shape (N,), bool.
        """
        pts = _as_points(points, "points")
        if len(pts) == 0:
            return np.zeros(0, dtype=bool)
        occ = self.scene.compute_occupancy(self._o3d.core.Tensor(pts), nsamples=self.nsamples)
        return occ.numpy() > 0.5

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance ``(N,)`` float64 from each point ``(N, 3)`` to the surface."""
        pts = _as_points(points, "points")
        if len(pts) == 0:
            return np.zeros(0)
        return self.scene.compute_distance(self._o3d.core.Tensor(pts)).numpy().astype(np.float64)

    def cast_rays(
        self, origins: np.ndarray, directions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """First intersection of each ray with the mesh.

        Parameters
        ----------
        origins : numpy.ndarray
            Shape (N, 3).
        directions : numpy.ndarray
            Shape (N, 3), unit vectors (``t_hit`` is in units of their length).

        Returns
        -------
        t_hit : numpy.ndarray
            Shape (N,), float64 distance to the first hit, ``inf`` where the ray misses.
        normals : numpy.ndarray
            Shape (N, 3), float64 outward unit normal of the hit triangle (zeros on a miss).
            A ray that starts inside the mesh hits from the inside: ``normals . direction > 0``.
        """
        o = _as_points(origins, "origins")
        d = _as_points(directions, "directions")
        if o.shape != d.shape:
            raise ValueError(f"origins {o.shape} and directions {d.shape} must have equal shapes")
        if len(o) == 0:
            return np.zeros(0), np.zeros((0, 3))
        rays = self._o3d.core.Tensor(np.concatenate([o, d], axis=1))
        out = self.scene.cast_rays(rays)
        t_hit = out["t_hit"].numpy().astype(np.float64)
        ids = out["primitive_ids"].numpy().astype(np.int64)
        hit = np.isfinite(t_hit) & (ids < len(self.face_normals))
        t_hit[~hit] = np.inf
        normals = np.zeros((len(o), 3))
        normals[hit] = self.face_normals[ids[hit]]
        return t_hit, normals


def _as_points(array: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(array, dtype=np.float32)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def sample_surface(
    mesh: trimesh.Trimesh, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform random points on the surface and their outward face normals.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Outward-wound mesh.
    rng : numpy.random.Generator
        A seed is drawn from it, so the same generator state gives the same points.
    n : int
        Number of points.

    Returns
    -------
    points : numpy.ndarray
        Shape (n, 3), float32.
    normals : numpy.ndarray
        Shape (n, 3), float32 unit vectors.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    points, face_index = trimesh.sample.sample_surface(mesh, n, seed=_seed(rng))
    normals = np.asarray(mesh.face_normals)[face_index]
    return points.astype(np.float32), normals.astype(np.float32)


def sample_query_points(
    oracle: OccupancyOracle,
    mesh: trimesh.Trimesh,
    rng: np.random.Generator,
    n_uniform: int = 512,
    n_surface: int = 512,
    surface_std: float = 0.02,
    surface_sampler: Literal["uniform", "sharp_edges"] = "uniform",
    sharp_angle: float = 30.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's occupancy training points: uniform in the cube, then near the surface.

    Parameters
    ----------
    oracle : OccupancyOracle
        Oracle of ``mesh``.
    mesh : trimesh.Trimesh
        The shape, inside [-0.5, 0.5]^3.
    rng : numpy.random.Generator
        Source of randomness.
    n_uniform : int
        Points drawn uniformly in [-0.5, 0.5]^3 (first in the output).
    n_surface : int
        Surface points plus isotropic Gaussian noise of std ``surface_std``, clipped to the
        cube (last in the output).
    surface_std : float
        Noise scale in units of the cube's side.
    surface_sampler : str
        Where the near-surface points start: ``uniform`` surface samples, or ``sharp_edges``
        (Dora's sharp edge sampling, the pre-grasp paper's Sec. 4.2.5): half of them on the salient
        edges (:func:`zoo.geometry.sharp_edges.sample_sharp_edges`, dihedral angle above
        ``sharp_angle`` degrees), the rest, and all of them on a smooth mesh, uniform.
    sharp_angle : float
        The salient edges' dihedral angle threshold, degrees.

    Returns
    -------
    points : numpy.ndarray
        Shape (n_uniform + n_surface, 3), float32.
    occupancy : numpy.ndarray
        Shape (n_uniform + n_surface,), bool, True inside.
    """
    if n_uniform < 0 or n_surface < 0 or surface_std < 0:
        raise ValueError("n_uniform, n_surface and surface_std must be >= 0")
    uniform = rng.uniform(-0.5, 0.5, size=(n_uniform, 3))
    if surface_sampler not in ("uniform", "sharp_edges"):
        raise ValueError(
            f"surface_sampler must be 'uniform' or 'sharp_edges', got {surface_sampler!r}"
        )
    edges = np.zeros((0, 3))
    if surface_sampler == "sharp_edges":
        edges = sample_sharp_edges(mesh, rng, n_surface // 2, sharp_angle)
    uniform_surface, _ = sample_surface(mesh, rng, n_surface - len(edges))
    surface = np.concatenate([edges, uniform_surface])
    near = surface + rng.normal(0.0, surface_std, size=(n_surface, 3))
    points = np.concatenate([uniform, np.clip(near, -0.5, 0.5)]).astype(np.float32)
    return points, oracle.contains(points)


def grid_points(resolution: int) -> np.ndarray:
    """Voxel centres of a ``resolution``^3 grid over the cube [-0.5, 0.5]^3.

    Parameters
    ----------
    resolution : int
        Voxels per side, R.

    Returns
    -------
    numpy.ndarray
        Shape (R^3, 3), float32, C order: row ``(i * R + j) * R + k`` is ``(x_i, y_j, z_k)``
        with ``x_i = (i + 0.5) / R - 0.5``, so ``reshape(R, R, R)`` of any per-point value gives
        ``grid[x, y, z]``.
    """
    if resolution < 1:
        raise ValueError(f"resolution must be >= 1, got {resolution}")
    axis = (np.arange(resolution) + 0.5) / resolution - 0.5
    xyz = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
    return xyz.reshape(-1, 3).astype(np.float32)


def occupancy_grid(oracle: OccupancyOracle, resolution: int) -> np.ndarray:
    """Occupancy of the voxel centres of :func:`grid_points`.

    Returns
    -------
    numpy.ndarray
        Shape (R, R, R), bool, indexed ``[x, y, z]``.
    """
    return oracle.contains(grid_points(resolution)).reshape(resolution, resolution, resolution)
