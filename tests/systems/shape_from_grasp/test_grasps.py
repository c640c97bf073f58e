"""Kinematic grasp simulation: contacts on the surface, no penetration, quality, determinism."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from zoo.geometry import FAMILIES, OccupancyOracle, make_shape
from zoo.systems.shape_from_grasp.grasp_simulation import (
    DEFAULT_MIN_QUALITY,
    grasp_quality,
    simulate_grasps,
)
from zoo.systems.shape_from_grasp.hand import HandModel


def _surface_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Exact unsigned distance (K,) of points to the mesh, by brute force over all triangles."""
    points = np.asarray(points, dtype=np.float64)
    triangles = np.repeat(mesh.triangles[None], len(points), axis=0).reshape(-1, 3, 3)
    repeated = np.repeat(points, len(mesh.faces), axis=0)
    closest = trimesh.triangles.closest_point(triangles, repeated)
    return np.linalg.norm(closest - repeated, axis=1).reshape(len(points), -1).min(axis=1)


def _link_and_palm_points(hand: HandModel, config: np.ndarray) -> np.ndarray:
    pose = hand.forward_kinematics(config)
    t = np.linspace(0.0, 1.0, 20)[:, None]
    joints = pose.joints
    links = joints[:, :3, None] + (joints[:, 1:, None] - joints[:, :3, None]) * t
    palm = hand.palm_points(21) @ pose.base_pose[:3, :3].T + pose.base_pose[:3, 3]
    return np.concatenate([links.reshape(-1, 3), palm])


@pytest.fixture(scope="module")
def simulated() -> list:
    """(family, mesh, oracle, grasps) for three shapes of each family."""
    rng = np.random.default_rng(0)
    out = []
    for family in FAMILIES:
        for _ in range(3):
            mesh = make_shape(family, rng)
            oracle = OccupancyOracle(mesh)
            out.append((family, mesh, oracle, simulate_grasps(mesh, oracle, rng, 4)))
    return out


def test_four_grasps_per_shape_quickly() -> None:
    rng = np.random.default_rng(1)
    meshes = [make_shape(f, rng) for f in FAMILIES for _ in range(3)]
    start = time.perf_counter()
    counts = [len(simulate_grasps(m, OccupancyOracle(m), rng, 4)) for m in meshes]
    per_shape = (time.perf_counter() - start) / len(meshes)
    assert counts == [4] * len(meshes)
    assert per_shape < 0.25  # typically 0.02-0.05 s; slack for a busy machine


def test_grasp_fields_have_documented_shapes(simulated) -> None:
    for _, _, _, grasps in simulated:
        assert len(grasps) == 4
        for g in grasps:
            k = len(g.contacts)
            assert 1 <= k <= 16
            assert g.contacts.shape == g.normals.shape == (k, 3)
            assert g.contact_finger.shape == (k,) and g.contact_finger.dtype == np.int8
            assert set(g.contact_finger.tolist()) <= {0, 1, 2, 3}
            assert g.fingertip_pos.shape == (4, 3) and g.fingertip_rot.shape == (4, 3, 3)
            assert g.base_pose.shape == (4, 4) and g.hand_config.shape == (18,)
            for arr in (g.contacts, g.normals, g.fingertip_pos, g.base_pose, g.hand_config):
                assert arr.dtype == np.float32
            assert g.quality >= DEFAULT_MIN_QUALITY
            assert g.quality == pytest.approx(grasp_quality(g.normals, g.contact_finger), abs=1e-4)


def test_contacts_lie_on_the_surface_with_outward_unit_normals(simulated) -> None:
    for _, mesh, oracle, grasps in simulated:
        for g in grasps:
            assert _surface_distance(mesh, g.contacts).max() < 1e-4
            np.testing.assert_allclose(np.linalg.norm(g.normals, axis=1), 1.0, atol=1e-5)
            assert not oracle.contains(g.contacts + 0.01 * g.normals).any()


def test_several_contacts_per_finger_and_several_fingers(simulated) -> None:
    contacts = [len(g.contacts) for *_, grasps in simulated for g in grasps]
    fingers = [len(np.unique(g.contact_finger)) for *_, grasps in simulated for g in grasps]
    assert min(fingers) >= 2
    assert np.mean(contacts) > 2 * np.mean(fingers)


def test_hand_does_not_reach_into_the_object(simulated) -> None:
    hand = HandModel()
    for _, _, oracle, grasps in simulated:
        for g in grasps:
            assert not oracle.contains(_link_and_palm_points(hand, g.hand_config)).any()


def test_same_seed_same_grasps() -> None:
    mesh = make_shape("composite", np.random.default_rng(2))
    oracle = OccupancyOracle(mesh)
    a = simulate_grasps(mesh, oracle, np.random.default_rng(5), 3)
    b = simulate_grasps(mesh, oracle, np.random.default_rng(5), 3)
    assert len(a) == len(b) == 3
    for ga, gb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ga.contacts, gb.contacts)
        np.testing.assert_array_equal(ga.hand_config, gb.hand_config)


def test_counts_caps_and_thresholds_are_respected() -> None:
    rng = np.random.default_rng(3)
    mesh = make_shape("box", rng)
    oracle = OccupancyOracle(mesh)
    assert simulate_grasps(mesh, oracle, rng, 0) == []
    assert len(simulate_grasps(mesh, oracle, rng, 2)) == 2
    capped = simulate_grasps(mesh, oracle, rng, 3, max_contacts=4)
    assert capped and all(len(g.contacts) <= 4 for g in capped)
    # every touching finger is kept before the cap spreads the rest
    assert all(len(np.unique(g.contact_finger)) >= 2 for g in capped)
    assert simulate_grasps(mesh, oracle, rng, 4, min_quality=100.0, max_tries=16) == []


def test_quality_formula() -> None:
    z = np.array([0.0, 0.0, 1.0])
    x = np.array([1.0, 0.0, 0.0])
    assert grasp_quality(np.zeros((0, 3)), np.zeros(0, dtype=np.int8)) == 0.0
    assert grasp_quality(np.array([z, -z]), np.array([0, 0])) == 1.0  # one finger only
    assert grasp_quality(np.array([z, -z]), np.array([0, 3])) == pytest.approx(12.0)
    assert grasp_quality(np.array([z, x]), np.array([0, 3])) == pytest.approx(
        2 + 10 * (1 - 0.5**0.5)
    )
    # three fingers on one side, the thumb opposite: balanced, four fingers
    normals = np.array([z, z, [0.1, 0, 0.99], -z])
    assert grasp_quality(normals, np.array([0, 1, 2, 3])) == pytest.approx(14.0, abs=1e-6)
