"""The pre-grasp paper's voxel system at tiny size: the voxel data, both VAE variants, the
class-conditional
latent diffusion under every objective, its evaluation table, `zoo sample`, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import run_zoo, tiny, zoo_at

from zoo.data.shape_specs import TEST_LAYOUT
from zoo.geometry.prompts import MAX_TOKENS
from zoo.recipe import load_recipe
from zoo.runs import fit
from zoo.systems.shape_from_grasp.datamodule import GraspDataModule
from zoo.systems.voxel_ldm.datamodule import VoxelDataModule

RECIPE = "recipes/voxel_ldm_class.yaml"


def overrides(**task: str) -> list[str]:
    return [*tiny(RECIPE, pictures=False), *(f"task.{k}={v}" for k, v in task.items())]


zoo = zoo_at


# -- data ------------------------------------------------------------------------------------------


def test_voxel_grids_are_the_grasp_datas_shapes(zoo_home):
    """The same families, seeds and splits as the tactile-exploration paper's data: its shapes, voxelised alike."""
    common = {"n_shapes": 9, "n_heldout": 2, "val_fraction": 0.34, "batch_size": 4}
    voxels = VoxelDataModule(resolution=16, **common)
    grasps = GraspDataModule(grid_resolution=16, n_surface_samples=16, grasps_per_shape=1,
                             n_uniform=8, n_surface=8, **common)  # fmt: skip
    voxels.setup()
    assert set(voxels.splits) == set(TEST_LAYOUT)
    for split in TEST_LAYOUT:
        n = len(grasps.family_names(split))
        assert n == len(voxels.labels(split))
        assert np.array_equal(voxels.grids(split), grasps.shape_grids(split, range(n)))
        assert [voxels.families[i] for i in voxels.labels(split)] == grasps.family_names(split)
    item = voxels.dataset("val")[0]
    assert item["grid"].shape == (16, 16, 16) and item["grid"].dtype == torch.bool
    assert set(item) == {"grid", "family", "index", "prompt", "views"}
    assert item["prompt"].shape == (MAX_TOKENS,) and item["views"].shape == (4, 4, 64, 64)


def write_grids(root: Path, families: dict[str, int], resolution: int = 16) -> None:
    rng = np.random.default_rng(0)
    for family, count in families.items():
        (root / family).mkdir(parents=True)
        for i in range(count):
            grid = np.zeros((resolution,) * 3, dtype=np.uint8)
            lo = rng.integers(2, 6, size=3)
            hi = lo + rng.integers(4, 8, size=3)
            grid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = 1
            np.save(root / family / f"{i}.npy", grid)


def test_grid_files_are_read_with_their_folder_as_class(zoo_home, tmp_path):
    write_grids(tmp_path / "grids", {"cube": 3, "slab": 3})
    data = VoxelDataModule(grids=str(tmp_path / "grids/**/*.npy"), resolution=16,
                           heldout_family=None, val_fraction=0.34)  # fmt: skip
    assert data.families == ["cube", "slab"]
    # 6 files: 2 val (a third), as many test, the rest train
    assert [len(data.labels(s)) for s in ("train", "val", "test")] == [2, 2, 2]
    first = np.load(sorted((tmp_path / "grids").rglob("*.npy"))[0]).astype(bool)
    every = np.concatenate([data.grids(s) for s in ("train", "val", "test")])
    assert any(np.array_equal(g, first) for g in every)


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((8, 8, 8)), "shape (8, 8, 8), expected (16, 16, 16)"),
        (np.full((16, 16, 16), 2), "values other than 0 and 1"),
    ],
    ids=["wrong-shape", "not-0-1"],
)
def test_a_bad_grid_file_is_a_one_line_error_and_nothing_is_written(
    zoo_home, tmp_path, bad, message
):
    write_grids(tmp_path / "grids", {"cube": 3})
    np.save(tmp_path / "grids" / "cube" / "bad.npy", bad)
    done = zoo(zoo_home, "fit", "recipes/voxel_vae.yaml", *tiny("recipes/voxel_vae.yaml"),
               f"data.grids={tmp_path}/grids/**/*.npy", "data.heldout_family=null")  # fmt: skip
    assert done.returncode == 2, done.stderr[-2000:]
    error = done.stderr.strip().splitlines()[-1]
    assert "bad.npy" in error and message in error, error
    assert not [p for p in (zoo_home / "runs").rglob("*") if p.is_file()]  # no run written


# -- VAE -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["light", "xcube"])
def test_both_vae_variants_train_and_report_their_table(zoo_home, variant):
    path = "recipes/voxel_vae.yaml"
    result = fit(load_recipe(path, [*tiny(path, pictures=False), f"task.vae.variant={variant}"]))
    metrics = result.metrics["metrics"]
    for split in ("test", "ood_test"):
        assert {f"{split}/{m}" for m in ("iou", "bce", "kl", "loss", "parameters")} <= set(metrics)
    task = torch.load(result.run.best_checkpoint, weights_only=False)["state_dict"]
    params = sum(v.numel() for k, v in task.items() if k.startswith("vae."))
    assert metrics["test/parameters"] == params
    assert 0 <= metrics["test/iou"] <= 1


def test_the_light_vae_takes_the_bottleneck_attention_of_implementation_1():
    from zoo.models.attention import SpatialSelfAttention
    from zoo.models.voxel_vae import VoxelVAE

    def bottleneck(vae):
        return [m for m in (*vae.encoder, *vae.decoder) if isinstance(m, SpatialSelfAttention)]

    light, xcube = VoxelVAE("light", 16, (8, 16)), VoxelVAE("xcube", 16, (8, 16))
    attended = VoxelVAE("light", 16, (8, 16), bottleneck_attention=True)
    assert not bottleneck(light) and len(bottleneck(xcube)) == 2  # as before, by default
    assert len(bottleneck(attended)) == 2 and bottleneck(attended)[0].qkv.in_features == 16
    extra = sum(p.numel() for m in bottleneck(attended) for p in m.parameters())
    count = lambda vae: sum(p.numel() for p in vae.parameters())  # noqa: E731
    assert count(attended) == count(light) + extra  # the light VAE, plus the attention alone
    grids = torch.rand(2, 16, 16, 16) > 0.5
    assert attended.decode(attended.encode(grids)[0]).shape == (2, 16, 16, 16)
    assert not bottleneck(VoxelVAE("xcube", 16, (8, 16), bottleneck_attention=False))


# -- the latent diffusion --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "objective",
    ["{name: flow_matching}", "{name: ddpm, prediction: v}", "{name: edm}"],
    ids=["flow_matching", "ddpm", "edm"],
)
def test_class_conditional_ldm_trains_and_evaluates_under_each_objective(shared, objective):
    result = fit(load_recipe(RECIPE, overrides(objective=objective)))
    metrics = result.metrics["metrics"]
    label = result.metrics["row"]
    val_rows = {label, "uncond", "retrieval", "vae_recon"}
    for row in val_rows:
        for name in ("mmd_cd", "cov_cd", "1nna_cd", "occupancy"):
            assert f"test/{row}/{name}" in metrics, (row, name)
    for row in (label, "retrieval", "vae_recon"):
        assert 0 <= metrics[f"test/{row}/accuracy"] <= 1
    assert "test/uncond/accuracy" not in metrics  # no class asked, nothing to score
    # the held-out family has no class: unconditional samples and the ceiling only
    assert {k.split("/")[1] for k in metrics if k.startswith("ood_test/")} == {
        "uncond",
        "vae_recon",
    }
    assert result.metrics["higher_is_better"]["cov_cd"] is True


def test_an_unconditional_ldm_without_a_classifier_reports_unscored_rows_and_pictures(shared):
    result = fit(
        load_recipe(
            RECIPE,
            [
                *tiny(RECIPE),
                "task.conditioner=null",
                "task.p_uncond=0",
                "task.guidance_scale=1",
                "task.classifier_stage=null",
            ],
        )  # fmt: skip
    )
    metrics = result.metrics["metrics"]
    assert result.metrics["row"] == "flow_uncond"
    for split in ("test", "ood_test"):
        assert {k.split("/")[1] for k in metrics if k.startswith(f"{split}/")} == {
            "flow_uncond",
            "vae_recon",
        }
    assert not [k for k in metrics if k.endswith("/accuracy")]  # no classifier, no score
    assert (result.run.path / "pictures" / "voxel_ldm_samples.png").stat().st_size > 0


def test_guidance_settings_are_checked_when_the_recipe_is_composed(shared):
    done = zoo(shared, "fit", RECIPE, *overrides(guidance_scale="-1"))
    assert done.returncode == 2 and "guidance_scale must be >= 0" in done.stderr, done.stderr[-800:]
    done = zoo(shared, "fit", RECIPE, *overrides(p_uncond="0", guidance_scale="3"))
    assert done.returncode == 2 and "set task.p_uncond > 0" in done.stderr, done.stderr[-800:]


@pytest.fixture
def ldm_checkpoint(shared) -> Path:
    return fit(load_recipe(RECIPE, overrides())).run.best_checkpoint


def test_zoo_sample_writes_meshes_grids_and_a_picture_of_a_class(shared, ldm_checkpoint, tmp_path):
    out = tmp_path / "samples"
    done = zoo(shared, "sample", str(ldm_checkpoint), "--class", "box", "--guidance", "3",
               "--samples", "4", "--steps", "2", "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    grids = np.load(out / "box.npz")["probability"]
    assert grids.shape == (4, 16, 16, 16) and grids.min() >= 0 and grids.max() <= 1
    assert (out / "box.png").stat().st_size > 0
    written = [line.split(" ", 1)[1] for line in done.stdout.splitlines()]
    assert all(Path(p).exists() for p in written)
    again = zoo(shared, "sample", str(ldm_checkpoint), "--class", "box", "--guidance", "3",
                "--samples", "4", "--steps", "2", "--out", str(tmp_path / "again"))  # fmt: skip
    assert again.returncode == 0, again.stderr[-2000:]
    assert np.array_equal(np.load(tmp_path / "again" / "box.npz")["probability"], grids)


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--class", "teapot"],
            "class 'teapot' is unknown; this model's classes: box, revolution, superquadric",
        ),
        (["--class", "composite"], "'composite' is held out of training"),
        (["--class", "box", "--guidance", "-1"], "--guidance must be >= 0"),
        (["--guidance", "3"], "guides towards a condition: give --class too"),
    ],
    ids=["unknown-class", "held-out-class", "negative-guidance", "guidance-without-class"],
)
def test_zoo_sample_refuses_bad_input_writing_nothing(
    shared, ldm_checkpoint, tmp_path, args, message
):
    out = tmp_path / "samples"
    done = zoo(shared, "sample", str(ldm_checkpoint), *args, "--out", str(out))
    assert done.returncode == 2, done.stderr[-2000:]
    assert message in done.stderr.strip().splitlines()[-1]
    assert not out.exists()


def test_zoo_prepare_of_a_voxel_recipe_pictures_grids_by_family(zoo_home, tmp_path):
    picture = tmp_path / "grids.png"
    result = run_zoo(
        zoo_home, "prepare", "recipes/voxel_vae.yaml", *tiny("recipes/voxel_vae.yaml"),
        "--picture", str(picture),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "train 6 shapes" in result.stdout
    from PIL import Image

    assert Image.open(picture).size[1] > 300  # a row a family
