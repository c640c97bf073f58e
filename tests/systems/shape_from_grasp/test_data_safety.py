"""Bad data is refused at preparation, naming the offending mesh file, shape or grasp file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import TINY_DATA

import zoo.data.shape_specs as shape_specs
import zoo.systems.shape_from_grasp.grasp_data as grasp_data
from zoo.errors import UsageError, ZooError
from zoo.geometry.mesh_io import load_mesh
from zoo.recipe import load_recipe
from zoo.registry import DATAMODULES
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule
from zoo.systems.shape_from_grasp.grasp_file import read_grasp_file


@pytest.fixture(autouse=True)
def own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A cache of this test's own: a refused preparation must write nothing there."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("ZOO_CACHE", str(cache))
    return cache


def tiny_datamodule(*overrides: str) -> GraspDataModule:
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*TINY_DATA, *overrides])
    return DATAMODULES.build(recipe.cfg["data"], "data")


# -- mesh files ---------------------------------------------------------------------------------


def _obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """An OBJ written by hand, so NaN and inf reach the file as they are."""
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def nan_obj(path: Path) -> Path:
    box = trimesh.creation.box()
    vertices = box.vertices.copy()
    vertices[0, 1] = np.nan
    return _obj(path, vertices, box.faces)


def inf_ply(path: Path) -> Path:
    box = trimesh.creation.box()
    vertices = box.vertices.copy()
    vertices[3, 2] = np.inf
    trimesh.Trimesh(vertices, box.faces, process=False).export(path)
    return path


def empty_obj(path: Path) -> Path:
    path.write_text("# exported without geometry\n")
    return path


def empty_ply(path: Path) -> Path:
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
    )
    return path


def point_obj(path: Path) -> Path:
    """A closed box's faces on eight copies of one point: watertight by its edges, no area."""
    box = trimesh.creation.box()
    return _obj(path, np.zeros_like(box.vertices), box.faces)


@pytest.mark.parametrize(
    "write, name, message",
    [
        (nan_obj, "nan.obj", "1 of 8 vertices have NaN or infinite coordinates"),
        (inf_ply, "inf.ply", "1 of 8 vertices have NaN or infinite coordinates"),
        (empty_obj, "empty.obj", "the mesh is empty"),
        (empty_ply, "empty.ply", "the mesh is empty"),
        (point_obj, "point.obj", "degenerate (surface area 0"),
    ],
)
def test_a_bad_mesh_file_is_refused_naming_the_file_and_the_problem(tmp_path, write, name, message):
    path = write(tmp_path / name)
    with pytest.raises(UsageError) as info:
        load_mesh(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text


def write_good_meshes(root: Path) -> None:
    (root / "boxes").mkdir(parents=True)
    for i in range(3):
        trimesh.creation.box(extents=[1 + i, 2, 3]).export(root / "boxes" / f"box{i}.obj")


def test_preparation_stops_at_a_nan_mesh_file_and_writes_no_cache(tmp_path, own_cache):
    write_good_meshes(tmp_path / "meshes")
    bad = nan_obj(tmp_path / "meshes" / "boxes" / "broken.obj")
    dm = tiny_datamodule(f"data.meshes={tmp_path}/meshes/**/*.obj", "data.heldout_family=null")
    with pytest.raises(UsageError, match=f"{bad}: .*NaN or infinite"):
        dm.prepare_data(progress=False)
    data = own_cache / "data"
    assert not data.exists() or not list(data.iterdir())  # neither a cache nor a temp folder


# -- each shape's prepared arrays ---------------------------------------------------------------


def corrupt_first_shape(key: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the first prepared shape's ``key`` array hold a NaN."""
    real = grasp_data.prepare_shape
    calls = []

    def prepare_shape(mesh, rng, settings):
        record = real(mesh, rng, settings)
        if not calls:
            record[key] = record[key].copy()
            record[key].reshape(-1)[0] = np.nan
        calls.append(1)
        return record

    monkeypatch.setattr(grasp_data, "prepare_shape", prepare_shape)


@pytest.mark.parametrize("key", ["points", "surface", "contacts"])
def test_a_procedural_shape_with_non_finite_arrays_is_named_by_family_and_seed(
    key, monkeypatch, own_cache
):
    corrupt_first_shape(key, monkeypatch)
    dm = tiny_datamodule("data.n_shapes=4", "data.n_heldout=0", "data.heldout_family=null")
    c = dm.config
    specs = shape_specs.procedural_specs(4, c["families"], None, 0, c["val_fraction"], c["seed"])
    first = specs["train"][0]  # prepared first
    with pytest.raises(ZooError) as info:
        dm.prepare_data(progress=False)
    text = str(info.value)
    assert f"procedural shape {first.family!r} seed {first.seed}" in text
    assert f"{key!r} has 1 NaN or infinite values" in text
    assert not list((own_cache / "data").iterdir())


def test_a_mesh_file_shape_with_non_finite_arrays_names_the_file(tmp_path, monkeypatch):
    write_good_meshes(tmp_path / "meshes")
    corrupt_first_shape("contacts", monkeypatch)
    dm = tiny_datamodule(f"data.meshes={tmp_path}/meshes/**/*.obj", "data.heldout_family=null")
    first = tmp_path / "meshes" / "boxes"
    with pytest.raises(UsageError, match=f"mesh file {first}/box.\\.obj: 'contacts' has 1 NaN"):
        dm.prepare_data(progress=False)


def test_a_shape_without_surface_samples_is_refused(own_cache):
    with pytest.raises(UsageError, match="n_surface_samples must be at least 1, got 0"):
        tiny_datamodule("data.n_surface_samples=0", "data.n_shapes=2", "data.n_heldout=0")
    assert "no surface samples" in grasp_data.shape_problem({"surface": np.zeros((0, 3))})


# -- grasp files ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "data, message",
    [
        ({"contacts": [[0, float("nan"), 0]], "normals": [[0, 0, 1]]}, "'contacts' contains NaN"),
        ({"contacts": [[0, 0, 0]], "normals": [[float("inf"), 0, 1]]}, "'normals' contains NaN"),
        ({"contacts": [], "normals": []}, "'contacts' is empty"),
    ],
)
@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_a_bad_grasp_file_is_a_usage_error_naming_the_file(tmp_path, data, message, suffix):
    path = tmp_path / f"grasp{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps(data))  # json writes NaN and Infinity, which it reads back
    else:
        np.savez(path, **{k: np.asarray(v, dtype=np.float32) for k, v in data.items()})
    with pytest.raises(UsageError) as info:
        read_grasp_file(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)
