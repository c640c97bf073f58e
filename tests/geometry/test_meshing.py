"""Meshes from grids, retrieval by contact fit and grasp files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from zoo.geometry.meshing import grid_to_mesh, sample_mesh_surface
from zoo.geometry.occupancy import grid_points
from zoo.systems.shape_from_grasp import ContactRetrieval
from zoo.systems.shape_from_grasp.grasp_file import (
    GraspFileError,
    read_grasp_file,
    write_grasp_file,
)
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp


def test_grid_to_mesh_of_a_sphere_has_its_volume_and_place():
    R = 40
    centres = grid_points(R).reshape(R, R, R, 3)
    inside = np.linalg.norm(centres - [0.1, 0.0, -0.05], axis=-1) < 0.3
    mesh = grid_to_mesh(inside.astype(np.float32))
    assert mesh.is_watertight
    assert abs(mesh.volume - 4 / 3 * np.pi * 0.3**3) / (4 / 3 * np.pi * 0.3**3) < 0.08
    assert np.allclose(mesh.bounds.mean(0), [0.1, 0.0, -0.05], atol=1.5 / R)
    assert grid_to_mesh(np.zeros((8, 8, 8))) is None
    assert sample_mesh_surface(None, 10).shape == (1, 3)
    assert sample_mesh_surface(mesh, 50).shape == (50, 3)


def test_contact_retrieval_matches_brute_force():
    rng = np.random.default_rng(0)
    surfaces = rng.random((6, 50, 3)) - 0.5
    contacts = rng.random((3, 4, 3)) - 0.5
    mask = np.array([[1, 1, 1, 0], [1, 1, 1, 1], [1, 0, 0, 0]], bool)
    found = ContactRetrieval(surfaces).query(contacts, mask)
    for b in range(3):
        c = contacts[b][mask[b]]
        scores = [np.linalg.norm(c[:, None] - s[None], axis=-1).min(1).mean() for s in surfaces]
        assert found[b] == int(np.argmin(scores))


def grasp() -> Grasp:
    return Grasp(
        contacts=np.array([[0.1, 0.2, 0.3], [-0.1, 0.0, 0.2]], np.float32),
        normals=np.array([[0, 0, 1], [-1, 0, 0]], np.float32),
        contact_finger=np.array([0, 3], np.int8),
        fingertip_pos=np.zeros((4, 3), np.float32),
        fingertip_rot=np.tile(np.eye(3, dtype=np.float32), (4, 1, 1)),
        base_pose=np.eye(4, dtype=np.float32),
        hand_config=np.arange(18, dtype=np.float32) / 100,
        quality=12.0,
    )


def test_grasp_file_round_trip(tmp_path):
    path = write_grasp_file(tmp_path / "g.json", grasp())
    back = read_grasp_file(path)
    assert np.allclose(back["contacts"], grasp().contacts) and np.allclose(
        back["normals"], grasp().normals
    )
    assert back["hand_config"].shape == (18,) and back["fingertips"].shape == (4, 3)


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"contacts": [[0, 0, 0, 0]], "normals": [[0, 0, 1]]},
            r"'contacts' has shape \(1, 4\), expected \(Kx3\)",
        ),
        ({"contacts": [[0, float("nan"), 0]], "normals": [[0, 0, 1]]}, "NaN"),
        ({"contacts": [[0, 0, 0.9]], "normals": [[0, 0, 1]]}, "outside the cube"),
        ({"contacts": [[0, 0, 0]], "normals": [[0, 0, 0]]}, "zero vector"),
        ({"contacts": [[0, 0, 0]]}, "missing 'normals'"),
        (
            {"contacts": [[0, 0, 0], [0, 0, 0.1]], "normals": [[0, 0, 1]]},
            "2 contacts but 1 normals",
        ),
    ],
)
def test_bad_grasp_files_are_refused(tmp_path, data, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data).replace("NaN", "NaN"))
    with pytest.raises(GraspFileError, match=message):
        read_grasp_file(path)
