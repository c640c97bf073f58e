"""Sharp edge sampling: points on the salient edges of a box, none on a smooth sphere, and the
near-surface query points it starts from."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from zoo.geometry.occupancy import OccupancyOracle, sample_query_points
from zoo.geometry.sharp_edges import salient_edges, sample_sharp_edges

HALF = 0.2


def on_box_edge(points: np.ndarray, half: float = HALF, tol: float = 1e-6) -> np.ndarray:
    """A point lies on an edge of the axis-aligned box of half-side ``half`` where two of its
    coordinates are at ±half and the third within."""
    at_face = np.isclose(np.abs(points), half, atol=tol)
    inside = np.abs(points) <= half + tol
    return (at_face.sum(axis=1) >= 2) & inside.all(axis=1)


def test_box_points_lie_on_its_edges_and_spread_over_them():
    box = trimesh.creation.box((2 * HALF,) * 3)
    points = sample_sharp_edges(box, np.random.default_rng(0), 48)
    assert points.shape == (48, 3)
    assert on_box_edge(points).all()
    # farthest point sampling reaches every one of the 12 edges
    edges = {
        tuple(np.round(np.sign(p) * np.isclose(np.abs(p), HALF, atol=1e-6), 0)) for p in points
    }
    assert len(edges) == 12


def test_a_smooth_mesh_has_no_salient_edge():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    assert len(salient_edges(sphere, angle=30)) == 0
    assert sample_sharp_edges(sphere, np.random.default_rng(0), 10).shape == (0, 3)


def test_sharp_edge_query_points_start_half_on_the_edges():
    box = trimesh.creation.box((2 * HALF,) * 3)
    rng = np.random.default_rng(1)
    points, occ = sample_query_points(
        OccupancyOracle(box), box, rng, 10, 40, surface_std=0.0, surface_sampler="sharp_edges"
    )
    near = points[10:]
    assert on_box_edge(near[:20]).all()
    assert on_box_edge(near[20:]).mean() < 0.5  # the rest uniform on the faces
    assert occ.shape == (50,)


def test_unknown_sampler_is_refused():
    box = trimesh.creation.box((0.4,) * 3)
    with pytest.raises(ValueError, match="surface_sampler"):
        sample_query_points(OccupancyOracle(box), box, np.random.default_rng(0), 1, 1,
                            surface_sampler="edges")  # fmt: skip
