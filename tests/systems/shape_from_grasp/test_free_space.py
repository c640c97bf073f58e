"""Free space: the points a grasp's closing fingers swept lie outside the true shape, and a
planned touch measures the shape only where it is executed."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from zoo.geometry import OccupancyOracle, make_shape
from zoo.systems.shape_from_grasp.active_touch import touch_candidates
from zoo.systems.shape_from_grasp.grasp_simulation import (
    FREE_CLEARANCE,
    execute_touch,
    simulate_grasps,
)

HALF = np.array([0.2, 0.15, 0.3])  # the box's half extents


def _box_distance(points: np.ndarray) -> np.ndarray:
    """Signed distance to the axis-aligned box (negative inside), in closed form."""
    q = np.abs(points) - HALF
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0)


@pytest.fixture(scope="module")
def box() -> tuple[trimesh.Trimesh, OccupancyOracle]:
    mesh = trimesh.creation.box(extents=2 * HALF)
    return mesh, OccupancyOracle(mesh)


def test_swept_points_are_outside_the_true_shape(box) -> None:
    mesh, oracle = box
    grasps = simulate_grasps(mesh, oracle, np.random.default_rng(0), 4, n_free=32)
    assert len(grasps) == 4
    for grasp in grasps:
        assert grasp.free_points.shape == (32, 3)
        assert grasp.free_points.dtype == np.float32
        # outside the box and clear of its surface, by the box's closed-form distance
        assert _box_distance(grasp.free_points).min() > FREE_CLEARANCE - 1e-6
        # and near the hand: where its fingers were, not anywhere in the cube
        hand_base = grasp.base_pose[:3, 3]
        assert np.linalg.norm(grasp.free_points - hand_base, axis=1).max() < 0.6


def test_free_space_changes_no_grasp() -> None:
    mesh = make_shape("revolution", np.random.default_rng(3))
    oracle = OccupancyOracle(mesh)
    plain = simulate_grasps(mesh, oracle, np.random.default_rng(1), 4)
    with_free = simulate_grasps(mesh, oracle, np.random.default_rng(1), 4, n_free=16)
    assert [len(g.free_points) for g in plain] == [0] * 4
    for a, b in zip(plain, with_free, strict=True):
        np.testing.assert_array_equal(a.contacts, b.contacts)
        np.testing.assert_array_equal(a.hand_config, b.hand_config)
    assert all(len(g.free_points) == 16 for g in with_free)


def test_a_planned_touch_meets_the_shape_only_when_executed(box) -> None:
    mesh, oracle = box
    candidates = touch_candidates(4, 2)
    touched = 0
    for c in range(len(candidates)):
        grasp = execute_touch(mesh, oracle, candidates.rotations[c], candidates.positions[c],
                              candidates.joints, n_free=16)  # fmt: skip
        if grasp is None:
            continue
        # the hand kept the planned orientation and came no closer than the guarded move let it
        np.testing.assert_allclose(grasp.base_pose[:3, :3], candidates.rotations[c], atol=1e-5)
        depth = (grasp.base_pose[:3, 3] - candidates.positions[c]) @ candidates.rotations[c][:, 2]
        assert depth <= 1e-6
        if len(grasp.contacts):
            touched += 1
            assert np.abs(_box_distance(grasp.contacts)).max() < 2e-3  # on the surface
        assert _box_distance(grasp.free_points).min() > FREE_CLEARANCE - 1e-6
    assert touched >= len(candidates) // 2


def test_a_touch_far_from_any_shape_measures_free_space_only() -> None:
    mesh = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    mesh.apply_translation((0.4, 0.4, -0.4))  # a corner of the cube, out of the fingers' way
    candidates = touch_candidates(1, 1)  # straight from the top
    grasp = execute_touch(mesh, OccupancyOracle(mesh), candidates.rotations[0],
                          candidates.positions[0], candidates.joints, n_free=16)  # fmt: skip
    assert grasp is not None and len(grasp.contacts) == 0
    assert len(grasp.free_points) == 16
