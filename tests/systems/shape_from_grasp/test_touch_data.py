"""Candidate touches of training shapes: executed as zoo touches executes them, and cached."""

from __future__ import annotations

import numpy as np
import pytest

from zoo.geometry.occupancy import OccupancyOracle
from zoo.geometry.shapes import make_shape
from zoo.systems.shape_from_grasp.active_touch import touch_candidates
from zoo.systems.shape_from_grasp.grasp_simulation import execute_touch
from zoo.systems.shape_from_grasp.touch_data import candidate_touches


def _mesh_arrays(meshes: list) -> dict[str, np.ndarray]:
    """Meshes laid out as a prepared split holds them: concatenated, with offsets."""
    vertex_offsets = np.cumsum([0, *(len(m.vertices) for m in meshes)])
    face_offsets = np.cumsum([0, *(len(m.faces) for m in meshes)])
    return {
        "mesh_vertices": np.concatenate([m.vertices for m in meshes]).astype(np.float32),
        "vertex_offsets": vertex_offsets,
        "mesh_faces": np.concatenate([m.faces for m in meshes]).astype(np.int64),
        "face_offsets": face_offsets,
    }


def test_candidate_touches_are_the_drawn_candidates_executed_on_each_shape(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_CACHE", str(tmp_path / "cache"))
    meshes = [make_shape(f, np.random.default_rng(i)) for i, f in enumerate(("box", "revolution"))]
    arrays = _mesh_arrays(meshes)
    touched = candidate_touches(arrays, 3, max_contacts=6, free_points=8, n_directions=4,
                                n_rolls=2, workers=1, progress=False)  # fmt: skip
    assert touched["contacts"].shape == (2, 3, 6, 3) and touched["free_points"].shape == (
        2,
        3,
        8,
        3,
    )
    assert touched["grasp_mask"].all()
    candidates = touch_candidates(4, 2)
    measured = 0
    for i in range(2):
        chosen = np.random.default_rng((0, 24, i)).choice(8, 3, replace=False)
        assert len(set(chosen.tolist())) == 3
        v = arrays["mesh_vertices"][arrays["vertex_offsets"][i] : arrays["vertex_offsets"][i + 1]]
        mesh = meshes[i]
        np.testing.assert_allclose(v, mesh.vertices, atol=1e-6)
        for t, c in enumerate(chosen):
            grasp = execute_touch(mesh, OccupancyOracle(mesh), candidates.rotations[c],
                                  candidates.positions[c], candidates.joints, max_contacts=6,
                                  n_free=8)  # fmt: skip
            k = 0 if grasp is None else len(grasp.contacts)
            assert touched["contact_mask"][i, t].sum() == k
            measured += k
            if k:
                np.testing.assert_allclose(touched["contacts"][i, t, :k], grasp.contacts, atol=1e-5)
    assert measured > 0  # some touches met the shapes
    # made once: a second call reads the cached entry
    (entry,) = (tmp_path / "cache" / "touches").iterdir()
    stamp = (entry / "touches.npz").stat().st_mtime_ns
    again = candidate_touches(arrays, 3, max_contacts=6, free_points=8, n_directions=4,
                              n_rolls=2, workers=1, progress=False)  # fmt: skip
    assert (entry / "touches.npz").stat().st_mtime_ns == stamp
    for key, value in touched.items():
        np.testing.assert_array_equal(again[key], value)


def test_candidate_touches_refuse_data_without_meshes_or_too_many_touches() -> None:
    with pytest.raises(KeyError, match="need the split's meshes"):
        candidate_touches({"mesh_vertices": np.zeros((0, 3))}, 2, 4, 0)
    meshes = _mesh_arrays([make_shape("box", np.random.default_rng(0))])
    with pytest.raises(ValueError, match="per_shape must be within 1 and 8"):
        candidate_touches(meshes, 9, 4, 0, n_directions=4, n_rolls=2)


class _Data:
    """A training split of two shapes, two stored grasps each, as ShapeData hands it out."""

    def __init__(self, meshes: dict[str, np.ndarray] | None) -> None:
        self.arrays = {
            "grasp_mask": np.array([[True, False], [True, True]]),
            "contacts": np.full((2, 2, 6, 3), 0.125, np.float32),
            "normals": np.zeros((2, 2, 6, 3), np.float32),
            "contact_mask": np.ones((2, 2, 6), bool),
            **(meshes or {}),
        }

    def split_arrays(self, split: str, keys) -> dict[str, np.ndarray]:
        missing = [k for k in keys if k not in self.arrays]
        if missing:
            raise KeyError(f"no {missing}")
        return {k: self.arrays[k] for k in keys}


def test_training_touch_sets_draw_from_the_stored_grasps_and_the_candidate_touches(
    tmp_path, monkeypatch
) -> None:
    import torch

    from zoo.errors import RecipeError
    from zoo.systems.shape_from_grasp.latent_flow import LatentFlowTask

    monkeypatch.setenv("ZOO_CACHE", str(tmp_path))
    meshes = _mesh_arrays([make_shape(f, np.random.default_rng(i)) for i, f in
                           enumerate(("box", "superquadric"))])  # fmt: skip
    conditioner = type("C", (), {"batch_keys": ("contacts", "normals", "contact_mask")})()
    task = type("T", (), {})()  # the task's own state, as the methods read it
    task.__dict__.update(conditioner=conditioner, candidate_touches=3, touches=5,
                         _touch_arrays=None, shape_data=_Data(meshes), device="cpu")  # fmt: skip
    task.training_touches = lambda: LatentFlowTask.training_touches(task)
    arrays = task.training_touches()
    assert arrays["grasp_mask"].shape == (2, 5) and arrays["contacts"].shape == (2, 5, 6, 3)
    np.testing.assert_array_equal(arrays["grasp_mask"][:, 2:], True)  # the candidates' slots
    np.testing.assert_array_equal(arrays["contacts"][:, :2], 0.125)  # the stored grasps first
    torch.manual_seed(0)
    batch = {"index": torch.tensor([0, 1] * 32), "grasp": torch.zeros(64, dtype=torch.long)}
    out = LatentFlowTask.touch_batch(task, batch)
    assert out["contacts"].shape == (64, 5 * 6, 3) and "grasp" not in out
    # any valid slot may come first: a set of one touch is a candidate touch when its points
    # are not the stored grasps' 0.125 everywhere; over 64 items some are
    first = out["contacts"][:, :6][out["contact_mask"][:, :6]]
    assert (first != 0.125).any() and (first == 0.125).any()
    task.__dict__.update(_touch_arrays=None, shape_data=_Data(None))
    with pytest.raises(RecipeError, match="set task.candidate_touches=0"):
        task.training_touches()
