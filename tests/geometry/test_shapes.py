"""Procedural shapes: watertight volumes, upright, normalised, varied; mesh loading."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from zoo.geometry import FAMILIES, MeshError, load_mesh, make_shape, normalize_mesh
from zoo.geometry.shapes import _graspable_extents


@pytest.mark.parametrize("family", FAMILIES)
def test_shapes_are_watertight_volumes_in_the_cube(family: str) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        mesh = make_shape(family, rng)
        assert mesh.is_watertight and mesh.is_volume
        assert np.all(np.abs(mesh.vertices) <= 0.5)
        # normalised: bounding box centred, longest side 1 - 2 * margin
        np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-9)
        assert mesh.extents.max() == pytest.approx(0.9)


@pytest.mark.parametrize("family", FAMILIES)
def test_shapes_are_fast_and_deterministic(family: str) -> None:
    start = time.perf_counter()
    meshes = [make_shape(family, np.random.default_rng(seed)) for seed in range(10)]
    assert (time.perf_counter() - start) / 10 < 0.1  # typically 2-20 ms; slack for busy CI
    again = make_shape(family, np.random.default_rng(3))
    np.testing.assert_array_equal(again.vertices, meshes[3].vertices)
    volumes = [m.volume for m in meshes]
    assert len(set(np.round(volumes, 6))) == len(volumes), "ten seeds gave two equal shapes"


@pytest.mark.parametrize("family", ["revolution", "box", "superquadric"])
def test_shapes_stand_upright_with_a_random_yaw(family: str) -> None:
    rng = np.random.default_rng(1)
    yaws = []
    for _ in range(10):
        mesh = make_shape(family, rng)
        axes = mesh.principal_inertia_vectors  # rows; yaw only keeps one of them vertical
        vertical = np.argmax(np.abs(axes[:, 2]))
        assert abs(axes[vertical, 2]) == pytest.approx(1.0, abs=1e-6)
        horizontal = axes[(vertical + 1) % 3]
        yaws.append(np.arctan2(horizontal[1], horizontal[0]) % np.pi)
    assert np.ptp(yaws) > 0.5  # the yaw varies


def test_revolution_shapes_stand_on_a_flat_base() -> None:
    rng = np.random.default_rng(2)
    for _ in range(10):
        mesh = make_shape("revolution", rng)
        low = mesh.vertices[:, 2] < mesh.bounds[0, 2] + 1e-9
        assert low.sum() >= 8  # a ring of the profile's first point, not a tip


def test_box_family_has_random_aspect_ratios() -> None:
    rng = np.random.default_rng(2)
    # side lengths in the box's own frame (the random yaw widens the axis-aligned box)
    sides = [np.sort(make_shape("box", rng).bounding_box_oriented.extents) for _ in range(30)]
    ratios = np.array([s[:2] / s[2] for s in sides])
    assert ratios.min() < 0.3 and ratios.max() > 0.8
    # one side is always drawn narrow enough for the hand to grasp
    sides = np.array([_graspable_extents(rng) for _ in range(200)])
    assert np.all(sides.max(axis=1) == 1.0) and np.all(sides.min(axis=1) <= 0.65)


def test_unknown_family_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="unknown shape family 'sphere'") as info:
        make_shape("sphere", np.random.default_rng(0))
    for family in FAMILIES:
        assert family in str(info.value)


def _scaled_offset_box() -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=[4.0, 2.0, 1.0])
    box.apply_translation([10.0, -3.0, 7.0])
    return box


def test_normalize_mesh_centres_and_scales() -> None:
    box = _scaled_offset_box()
    out = normalize_mesh(box, margin=0.1)
    np.testing.assert_allclose(out.bounds, [[-0.4, -0.2, -0.1], [0.4, 0.2, 0.1]], atol=1e-12)
    np.testing.assert_allclose(box.bounds[0], [8.0, -4.0, 6.5])  # input untouched
    with pytest.raises(ValueError, match="margin"):
        normalize_mesh(box, margin=0.5)


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_load_mesh_normalises_any_scale_and_offset(tmp_path, suffix: str) -> None:
    path = tmp_path / f"box{suffix}"
    _scaled_offset_box().export(path)
    mesh = load_mesh(path)
    assert mesh.is_watertight and mesh.is_volume
    np.testing.assert_allclose(mesh.bounds, [[-0.45, -0.225, -0.1125], [0.45, 0.225, 0.1125]])


def test_load_mesh_concatenates_a_scene(tmp_path) -> None:
    a = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    b = trimesh.creation.icosphere(radius=0.5)
    b.apply_translation([3.0, 0.0, 0.0])
    path = tmp_path / "scene.glb"
    trimesh.Scene([a, b]).export(path)
    mesh = load_mesh(path)
    assert mesh.is_watertight
    assert mesh.extents[0] == pytest.approx(0.9)


def _open_box(path) -> None:
    box = trimesh.creation.box()
    box.update_faces(np.arange(len(box.faces)) != 0)  # drop one triangle: three open edges
    box.export(path)


def test_load_mesh_rejects_an_open_mesh_naming_the_file(tmp_path) -> None:
    path = tmp_path / "open.obj"
    _open_box(path)
    with pytest.raises(MeshError) as info:
        load_mesh(path)
    message = str(info.value)
    assert str(path) in message and "not watertight" in message and "3 open edges" in message
    assert "data.repair=true" in message and "\n" not in message


def test_load_mesh_repairs_a_small_hole_when_asked(tmp_path) -> None:
    path = tmp_path / "open.ply"
    _open_box(path)
    mesh = load_mesh(path, repair=True)
    assert mesh.is_watertight and mesh.is_volume


def test_load_mesh_says_when_repair_is_not_enough(tmp_path) -> None:
    path = tmp_path / "half.ply"
    sphere = trimesh.creation.icosphere()
    sphere.update_faces(sphere.triangles_center[:, 2] > 0)  # a bowl: one large hole
    sphere.export(path)
    with pytest.raises(MeshError, match="still not watertight"):
        load_mesh(path, repair=True)


def test_load_mesh_missing_or_unreadable_file(tmp_path) -> None:
    missing = tmp_path / "nope.obj"
    with pytest.raises(MeshError, match=str(missing)):
        load_mesh(missing)
    junk = tmp_path / "junk.ply"
    junk.write_bytes(b"ply\nthis is not a mesh\n")
    with pytest.raises(MeshError, match=str(junk)):
        load_mesh(junk)
