"""Occupancy oracle, query-point sampling and voxel grids."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from zoo.geometry import (
    OccupancyOracle,
    grid_points,
    make_shape,
    occupancy_grid,
    sample_query_points,
    sample_surface,
)


def _winding_number(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Generalised winding number (Van Oosterom-Strackee solid angles), an independent check."""
    a, b, c = (mesh.triangles[None, :, k] - points[:, None] for k in range(3))
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
    dots = (
        la * lb * lc
        + np.einsum("pfi,pfi->pf", a, b) * lc
        + np.einsum("pfi,pfi->pf", b, c) * la
        + np.einsum("pfi,pfi->pf", c, a) * lb
    )
    return np.arctan2(det, dots).sum(axis=1) / (2 * np.pi)


def test_contains_matches_an_analytic_sphere() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.3)
    oracle = OccupancyOracle(sphere)
    points = np.random.default_rng(0).uniform(-0.5, 0.5, size=(20000, 3))
    radius = np.linalg.norm(points, axis=1)
    clear = np.abs(radius - 0.3) > 0.003  # leave out the faceting band
    np.testing.assert_array_equal(oracle.contains(points)[clear], radius[clear] < 0.3)


def test_contains_matches_the_winding_number_on_random_shapes() -> None:
    rng = np.random.default_rng(1)
    for family in ("revolution", "composite"):
        mesh = make_shape(family, rng)
        points = rng.uniform(-0.5, 0.5, size=(200, 3))
        inside = _winding_number(mesh, points) > 0.5
        np.testing.assert_array_equal(OccupancyOracle(mesh).contains(points), inside)


def test_grid_points_order_is_x_y_z() -> None:
    points = grid_points(4)
    assert points.shape == (64, 3) and points.dtype == np.float32
    grid = points.reshape(4, 4, 4, 3)
    np.testing.assert_allclose(grid[1, 2, 3], [-0.125, 0.125, 0.375])
    np.testing.assert_allclose(points[0], [-0.375, -0.375, -0.375])


def test_occupancy_grid_of_an_off_centre_box() -> None:
    box = trimesh.creation.box(extents=[0.5, 0.25, 0.25])
    box.apply_translation([0.25, 0.0, -0.25])  # x in [0, 0.5], y in +-0.125, z in [-0.375, -0.125]
    grid = occupancy_grid(OccupancyOracle(box), 8)
    assert grid.shape == (8, 8, 8) and grid.dtype == bool
    expected = np.zeros((8, 8, 8), dtype=bool)
    expected[4:8, 3:5, 1:3] = True  # voxel centres (i + 0.5) / 8 - 0.5
    np.testing.assert_array_equal(grid, expected)


def test_cast_rays_distances_and_outward_normals() -> None:
    oracle = OccupancyOracle(trimesh.creation.box(extents=[0.4, 0.4, 0.4]))
    origins = np.array([[1.0, 0.0, 0.05], [0.0, -1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    directions = np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    t_hit, normals = oracle.cast_rays(origins, directions)
    np.testing.assert_allclose(t_hit[:3], [0.8, 0.8, 0.2], atol=1e-6)
    assert t_hit[3] == np.inf
    np.testing.assert_allclose(normals, [[1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, 0]], atol=1e-6)


def test_sample_query_points_counts_dtypes_and_balance() -> None:
    rng = np.random.default_rng(2)
    mesh = make_shape("superquadric", rng)
    points, occ = sample_query_points(OccupancyOracle(mesh), mesh, rng, 300, 200)
    assert points.shape == (500, 3) and points.dtype == np.float32
    assert occ.shape == (500,) and occ.dtype == bool
    assert np.all(np.abs(points) <= 0.5)
    # uniform points: occupied as often as the volume fills the cube
    assert occ[:300].mean() == pytest.approx(mesh.volume, abs=0.1)
    # near-surface points: about half inside
    assert 0.25 < occ[300:].mean() < 0.75


def test_sample_surface_is_deterministic_with_outward_normals() -> None:
    mesh = make_shape("box", np.random.default_rng(3))
    points, normals = sample_surface(mesh, np.random.default_rng(4), 256)
    again, _ = sample_surface(mesh, np.random.default_rng(4), 256)
    np.testing.assert_array_equal(points, again)
    assert points.dtype == normals.dtype == np.float32 and points.shape == (256, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    oracle = OccupancyOracle(mesh)
    assert not oracle.contains(points + 0.005 * normals).any()
    assert oracle.contains(points - 0.005 * normals).mean() > 0.95  # edges may poke out


def test_bad_shapes_say_what_to_pass() -> None:
    oracle = OccupancyOracle(trimesh.creation.box())
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        oracle.contains(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="equal shapes"):
        oracle.cast_rays(np.zeros((2, 3)), np.zeros((3, 3)))
