"""The built-in grasp dataset: splits, batches, caches and the user's own meshes."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from conftest import TINY_DATA, ZOO, zoo_env

from zoo.errors import RecipeError
from zoo.recipe import load_recipe
from zoo.registry import DATAMODULES, RegistryError
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule
from zoo.systems.shape_from_grasp.hand import HandModel


def tiny_datamodule(*overrides: str) -> GraspDataModule:
    recipe = load_recipe("recipes/vae_occupancy.yaml", [*TINY_DATA, *overrides])
    return DATAMODULES.build(recipe.cfg["data"], "data")


def test_splits_are_by_shape_test_is_drawn_as_val_and_the_heldout_family_is_halved():
    from zoo.data.shape_specs import procedural_specs

    dm = tiny_datamodule("data.n_shapes=12", "data.n_heldout=3")
    dm.setup()
    assert list(dm.splits) == ["train", "val", "test", "ood_val", "ood_test"]
    sizes = {name: len(split) for name, split in dm.splits.items()}
    assert sizes == {"train": 11, "val": 1, "test": 1, "ood_val": 2, "ood_test": 2}
    names = dm.splits["train"].families
    family = {k: {names[f] for f in v.arrays["family"]} for k, v in dm.splits.items()}
    assert family["ood_val"] == family["ood_test"] == {"composite"}
    assert "composite" not in family["train"] | family["val"] | family["test"]
    # no shape appears in two splits: their seeds differ, and so do their query points
    c = dm.config
    specs = procedural_specs(12, c["families"], "composite", 3, c["val_fraction"], c["seed"], True)
    seeds = [spec.seed for split in specs.values() for spec in split]
    assert len(seeds) == len(set(seeds)) == 17
    points = {k: v.arrays["points"] for k, v in dm.splits.items()}
    for a, b in [("train", "val"), ("train", "test"), ("val", "test"), ("ood_val", "ood_test")]:
        assert not any(np.allclose(x, y) for x in points[a] for y in points[b]), (a, b)
    # ood_val keeps shapes the whole held-out family had; ood_test's are new
    old = procedural_specs(12, c["families"], "composite", 3, c["val_fraction"], c["seed"])
    assert {s.seed for s in specs["ood_val"]} <= {s.seed for s in old["heldout"]}
    assert not {s.seed for s in specs["ood_test"]} & {s.seed for s in old["heldout"]}
    assert dm.eval_splits == ["test", "ood_test"]


def test_a_test_split_smaller_than_val_is_refused():
    with pytest.raises(RecipeError, match=r"n_test=1 is smaller than the val split \(2\)"):
        tiny_datamodule("data.n_shapes=20", "data.n_test=1")


def test_batches_have_the_documented_keys_shapes_and_frames():
    dm = tiny_datamodule()
    batch = next(iter(dm.val_dataloader()))
    B, R = 1, 8
    assert batch["points"].shape == (B, 1024, 3) and batch["occ"].dtype == torch.bool
    assert batch["contacts"].shape == (B, 16, 3) and batch["contact_mask"].shape == (B, 16)
    assert batch["fingertips"].shape == (B, 4, 3) and batch["hand_config"].shape == (B, 18)
    assert batch["grid"].shape == (B, R, R, R)
    assert batch["points"].abs().max() <= 0.5
    # the 18 numbers reproduce the fingertips through the hand's forward kinematics
    pose = HandModel().forward_kinematics(batch["hand_config"][0].numpy().astype(np.float64))
    assert np.allclose(pose.fingertip_pos, batch["fingertips"][0].numpy(), atol=1e-4)
    # occupancy of the query points agrees with the grid at the voxel containing them
    split = dm.splits["val"]
    grid = split.grid(0)
    idx = np.clip(((split.arrays["points"][0] + 0.5) * R).astype(int), 0, R - 1)
    agree = grid[idx[:, 0], idx[:, 1], idx[:, 2]] == split.arrays["occ"][0]
    assert agree.mean() > 0.8


def test_a_batch_is_assembled_at_once_as_its_items_one_by_one():
    """``__getitems__`` (one index a key) gives the batch the items give one by one: the same
    grasp drawn for each (epoch, shape), the same values and dtypes; the DataLoader passes it
    through as it is."""
    dm = tiny_datamodule("data.n_shapes=12")
    dm.setup()
    train = dm.dataset("train")
    keys = [(3, 5), (3, 0), (4, 5), (3, 7)]
    batch = train.__getitems__(keys)
    a = train.split.arrays
    for row, (epoch, i) in enumerate(keys):
        valid = np.flatnonzero(a["grasp_mask"][i])
        g = valid[np.random.default_rng((train.seed, epoch, i)).integers(len(valid))]
        assert batch["index"][row] == i and batch["grasp"][row] == g
        np.testing.assert_array_equal(batch["points"][row].numpy(), a["points"][i])
        np.testing.assert_array_equal(batch["contacts"][row].numpy(), a["contacts"][i, g])
        assert batch["family"][row] == int(a["family"][i])
        item = train[(epoch, i)]
        assert set(item) == set(batch)
        for key, value in item.items():
            assert value.dtype == batch[key].dtype and torch.equal(value, batch[key][row]), key
    assert batch["index"].dtype == torch.int64 and batch["occ"].dtype == torch.bool
    val = dm.dataset("val")
    loaded = next(iter(dm.val_dataloader()))
    expected = val.__getitems__(list(range(len(loaded["index"]))))
    assert set(loaded) == set(expected) and "grid" in loaded
    assert all(torch.equal(loaded[k], expected[k]) for k in loaded)


def test_prepared_cache_is_reused_and_leaves_no_temporary_folder(shared_cache):
    dm = tiny_datamodule("data.seed=3")
    folder = dm.prepare_data(progress=False)
    assert (folder / "meta.json").is_file()
    assert not list(folder.parent.glob(f"{folder.name}.tmp-*"))
    mtime = (folder / "train.npz").stat().st_mtime
    assert tiny_datamodule("data.seed=3", "data.batch_size=2").prepare_data() == folder
    assert (folder / "train.npz").stat().st_mtime == mtime
    assert tiny_datamodule("data.seed=4").cache_dir != folder


@pytest.mark.slow
def test_preparation_does_not_depend_on_the_number_of_processes():
    one = tiny_datamodule("data.seed=9", "data.prepare_workers=1", "data.n_shapes=20")
    two = tiny_datamodule("data.seed=9", "data.prepare_workers=2", "data.n_shapes=20")
    assert one.cache_dir == two.cache_dir
    from zoo.systems.shape_from_grasp.grasp_data import load_prepared

    a_dir = one.prepare_data(progress=False)
    a, _ = load_prepared(a_dir)
    import shutil

    shutil.rmtree(a_dir)
    b, _ = load_prepared(two.prepare_data(progress=False))
    for split in a:
        for key, value in a[split].arrays.items():
            assert np.array_equal(value, b[split].arrays[key]), (split, key)


def write_meshes(root: Path) -> None:
    for i in range(3):
        box = trimesh.creation.box(extents=[2 + i, 3, 4])
        box.apply_translation([10, -5, 3])  # any scale or offset: normalised into the cube
        (root / "boxes").mkdir(parents=True, exist_ok=True)
        box.export(root / "boxes" / f"box{i}.obj")
    for i in range(2):
        (root / "balls").mkdir(parents=True, exist_ok=True)
        trimesh.creation.icosphere(subdivisions=2, radius=3 + i).export(
            root / "balls" / f"ball{i}.ply"
        )


def test_users_meshes_become_the_dataset_with_folder_families(tmp_path):
    write_meshes(tmp_path / "meshes")
    dm = tiny_datamodule(f"data.meshes={tmp_path}/meshes/**/*.*", "data.heldout_family=balls")
    dm.setup()
    sizes = {name: len(split) for name, split in dm.splits.items()}
    assert sizes == {"train": 1, "val": 1, "test": 1, "ood_val": 1, "ood_test": 1}
    names = dm.splits["ood_val"].families
    for split in ("ood_val", "ood_test"):
        assert {names[f] for f in dm.splits[split].arrays["family"]} == {"balls"}
    mesh = dm.splits["train"].mesh(0)
    assert mesh.is_watertight
    assert np.isclose(mesh.extents.max(), 0.9, atol=1e-3) and np.allclose(
        mesh.bounds.mean(0), 0, atol=1e-3
    )


def test_a_mesh_that_is_not_watertight_is_named_in_one_line(tmp_path, zoo_home):
    write_meshes(tmp_path / "meshes")
    open_box = trimesh.creation.box()
    open_box.update_faces(np.arange(len(open_box.faces)) > 1)
    open_box.export(tmp_path / "meshes" / "boxes" / "open.obj")
    out = subprocess.run(
        [
            ZOO,
            "prepare",
            "recipes/vae_occupancy.yaml",
            *TINY_DATA,
            f"data.meshes={tmp_path}/meshes/**/*.obj",
        ],
        capture_output=True,
        text=True,
        env=zoo_env(zoo_home),
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert (
        "open.obj" in lines[-1]
        and "not watertight" in lines[-1]
        and lines[-1].startswith("zoo: error:")
    )
    assert "Traceback" not in out.stderr


def test_sharp_edge_sampling_is_a_data_setting_that_keeps_old_caches_valid():
    default = tiny_datamodule()
    explicit = tiny_datamodule("data.surface_sampler=uniform", "data.sharp_angle=30.0")
    sharp = tiny_datamodule("data.surface_sampler=sharp_edges")
    # a dataset prepared before the setting existed is the default's: same folder
    assert default.cache_dir == explicit.cache_dir != sharp.cache_dir
    with pytest.raises(RegistryError, match="data.surface_sampler: 'edges' is not allowed"):
        tiny_datamodule("data.surface_sampler=edges")


def test_sharp_edge_data_puts_near_surface_points_closer_to_the_edges(shared_cache):
    from zoo.geometry.sharp_edges import salient_edges

    def near_edges(sampler: str) -> float:
        """Share of shape 0's near-surface query points within 0.04 of a salient edge."""
        dm = tiny_datamodule("data.families=[box]", "data.heldout_family=null",
                             f"data.surface_sampler={sampler}")  # fmt: skip
        dm.setup()
        split = dm.splits["train"]
        near = split.arrays["points"][0][512:]  # n_uniform first, then the near-surface ones
        a, b = np.moveaxis(salient_edges(split.mesh(0)), 1, 0)  # (E, 3) segment ends
        t = np.clip(((near[:, None] - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1), 0, 1)
        closest = a + t[..., None] * (b - a)
        return float((np.linalg.norm(near[:, None] - closest, axis=-1).min(1) < 0.04).mean())

    uniform, sharp = near_edges("uniform"), near_edges("sharp_edges")
    assert sharp > uniform + 0.2, (sharp, uniform)  # half start on an edge, then offsets


def test_free_space_and_eval_grasps_are_stored_per_grasp_and_leave_old_caches_valid(shared_cache):
    plain = tiny_datamodule("data.free_points=0", "data.eval_grasps_per_shape=null")
    explicit = {
        k: v for k, v in plain.config.items() if k not in ("free_points", "eval_grasps_per_shape")
    }
    # a dataset prepared before these settings existed is the defaults' one: same folder
    assert plain.cache_dir == GraspDataModule(**explicit).cache_dir
    dm = tiny_datamodule("data.free_points=8", "data.eval_grasps_per_shape=3")
    assert dm.cache_dir != plain.cache_dir
    dm.setup()
    train, val = dm.splits["train"].arrays, dm.splits["val"].arrays
    assert train["grasp_mask"].shape[1] == 2 and val["grasp_mask"].shape[1] == 3  # G by split
    assert val["free_points"].shape == (len(val["grasp_mask"]), 3, 8, 3)
    # the free points of every stored grasp lie outside its shape, by the shape's own mesh
    from zoo.geometry import OccupancyOracle

    split = dm.splits["val"]
    oracle = OccupancyOracle(split.mesh(0))
    free = split.arrays["free_points"][0][split.arrays["free_mask"][0]]
    assert len(free) and not oracle.contains(free).any()
    item = dm.dataset("val")[0]
    assert item["free_points"].shape == (8, 3) and item["free_mask"].dtype == torch.bool
    with pytest.raises(RegistryError, match="free_points must be >= 0"):
        tiny_datamodule("data.free_points=-1")
