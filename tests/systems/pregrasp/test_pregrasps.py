"""The pre-grasp paper's pre-grasps: the gripper, antipodal candidates, jaw closing and force
closure on
shapes with known answers, ACRONYM's files, precision@k, and the experiment at a tiny size."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from acronym_files import write_acronym, write_acronym_set
from conftest import REPO, tiny, zoo_at, zoo_in_process

from zoo.errors import UsageError
from zoo.geometry.occupancy import OccupancyOracle
from zoo.metrics import PrecisionAtK, paired_bootstrap
from zoo.systems.pregrasp.antipodal import antipodal_pairs, sample_candidates
from zoo.systems.pregrasp.grasp_quality import (
    close_jaws,
    ferrari_canny,
    judge_grasps,
    mass_properties,
)
from zoo.systems.pregrasp.gripper import ParallelJawGripper, pose_from_axes

SCALE = 1 / 0.15  # the built-in shapes' gripper scale (cube units a metre)
GRIPPER = ParallelJawGripper.franka().scaled(SCALE)
BOX = trimesh.creation.box(extents=(0.2, 0.3, 0.4))  # x, y, z half sides 0.1, 0.15, 0.2


def top_grasp(axis, centre=(0.0, 0.0, 0.1)) -> np.ndarray:
    """A pose approaching straight down (-z) with closing axis ``axis``, pads' centre at
    ``centre``."""
    x = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return pose_from_axes(np.array([centre]), x[None], np.array([[0.0, 0, -1]]), GRIPPER.pad_depth)


def box_face_points(n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Points on the box's +-x and +y faces with their outward normals."""
    yz = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, n), np.linspace(-0.15, 0.15, n)), -1)
    yz = yz.reshape(-1, 2)
    plus_x = np.column_stack([np.full(len(yz), 0.1), yz])
    minus_x = np.column_stack([np.full(len(yz), -0.1), yz])
    plus_y = np.column_stack([yz[:, 0] * 0.9, np.full(len(yz), 0.15), yz[:, 1]])
    points = np.concatenate([plus_x, minus_x, plus_y])
    normals = np.repeat(np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0]]), len(yz), axis=0)
    return points, normals


def test_antipodal_pairs_join_opposite_faces_of_a_box_and_never_faces_across_an_edge():
    points, normals = box_face_points()
    faces = np.repeat([0, 1, 2], len(points) // 3)
    pairs = antipodal_pairs(points, normals, max_width=GRIPPER.opening, mu=0.5)
    assert len(pairs) > 0
    assert {frozenset(f) for f in faces[pairs]} == {frozenset({0, 1})}  # +x with -x, only
    d = points[pairs[:, 1]] - points[pairs[:, 0]]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    cone = np.cos(np.arctan(0.5))
    assert np.all(-np.einsum("ij,ij->i", normals[pairs[:, 0]], d) >= cone - 1e-9)
    assert np.all(np.einsum("ij,ij->i", normals[pairs[:, 1]], d) >= cone - 1e-9)
    # a box wider than the opening: the same faces 0.6 apart are out of reach
    wide = points * np.array([3.0, 1.0, 1.0])
    assert len(antipodal_pairs(wide, normals, max_width=GRIPPER.opening, mu=0.5)) == 0
    # a narrower cone keeps fewer of the oblique pairs
    assert 0 < len(antipodal_pairs(points, normals, GRIPPER.opening, mu=0.1)) < len(pairs)


def test_a_box_gripped_across_two_faces_holds_and_across_an_edge_does_not():
    oracle = OccupancyOracle(BOX)
    centre, radius = mass_properties(BOX)
    poses = np.concatenate([top_grasp([1, 0, 0]), top_grasp([1, 1, 0])])
    judged = judge_grasps(oracle, centre, radius, GRIPPER, poses, SCALE)
    assert judged.closed.tolist() == [True, True]
    assert not judged.collides.any()
    assert judged.success.tolist() == [True, False]
    # across the faces the wrench hull holds a ball; at the edges the pads touch two faces at
    # 45 degrees to the axis and the grasp is at best marginal
    assert judged.epsilon[0] > 0.1 and judged.epsilon[1] < 0.01
    closure = close_jaws(oracle, GRIPPER, poses[:1])
    np.testing.assert_allclose(closure.contacts[0, :, 0], [-0.1, 0.1], atol=1e-5)
    np.testing.assert_allclose(closure.normals[0], [[-1, 0, 0], [1, 0, 0]], atol=1e-6)
    assert judged.normal_angle[0] == pytest.approx(0.0, abs=1e-3)


def test_collisions_with_the_mesh_and_with_the_seen_cloud_are_found_in_one_query():
    oracle = OccupancyOracle(BOX)
    inside = top_grasp([1, 0, 0], centre=(0.0, 0.0, -0.3))  # the palm inside the box
    free = top_grasp([1, 0, 0])
    too_wide = top_grasp([0, 1, 0], centre=(0.0, 0.0, 0.1))  # fingers straddle y, 0.3 < 0.53
    beside = pose_from_axes(  # a finger box through the box's side wall
        np.array([[0.1 + GRIPPER.opening / 2 - 0.05, 0, 0.1]]), np.array([[1.0, 0, 0]]),
        np.array([[0.0, 0, -1]]), GRIPPER.pad_depth,
    )  # fmt: skip
    poses = np.concatenate([inside, free, too_wide, beside])
    assert GRIPPER.mesh_collisions(oracle, poses).tolist() == [True, False, False, True]
    points, _ = box_face_points()
    # the seen surface alone misses a finger buried inside the box: only the mesh shows it
    assert GRIPPER.cloud_collisions(points, poses).tolist() == [True, False, False, False]
    assert GRIPPER.points_between(points, free)[0] > 0


def test_jaws_that_close_on_nothing_fail():
    oracle = OccupancyOracle(BOX)
    away = top_grasp([1, 0, 0], centre=(2.0, 2.0, 0.1))
    judged = judge_grasps(oracle, *mass_properties(BOX), GRIPPER, away, SCALE)
    assert judged.closed.tolist() == [False] and judged.success.tolist() == [False]
    assert np.isnan(judged.normal_angle[0])


def test_ferrari_canny_of_a_two_finger_pinch_of_a_cube_equals_the_hand_computation():
    """Two soft fingers at the centres of opposite faces of a cube of half side a, radius r.

    The wrenches' hull is thinnest along a pure torsion about the grasp axis mixed with the
    tangential force-torque plane: the torsional extremes reach g = gamma / r along tau_x, the
    8-edge cones reach H = mu (a / r) cos(pi / 8) across it, and the largest ball in the hull
    has radius g H / sqrt(g^2 + H^2)."""
    a, r, mu, gamma = 0.5, np.sqrt(3) / 2, 0.5, 0.2
    contacts = np.array([[[-a, 0, 0], [a, 0, 0]]])
    inward = np.array([[[1.0, 0, 0], [-1, 0, 0]]])
    g, h = gamma / r, mu * (a / r) * np.cos(np.pi / 8)
    eps = ferrari_canny(contacts, inward, np.zeros(3), r, mu, gamma)
    assert eps[0] == pytest.approx(g * h / np.hypot(g, h), rel=1e-6)
    # contacts whose line leaves the friction cones: no force closure
    tilted = np.array([[[-a, 0, 0], [a, 0.8, 0]]])
    assert ferrari_canny(tilted, inward, np.zeros(3), r, mu, gamma)[0] == 0.0


def test_candidates_from_one_view_are_collision_free_against_what_was_seen():
    from zoo.geometry.shapes import make_shape
    from zoo.systems.pregrasp.depth_view import depth_view, random_camera

    rng = np.random.default_rng(0)
    mesh = make_shape("superquadric", rng)
    view = depth_view(OccupancyOracle(mesh), random_camera(rng), rng, 256, 48)
    assert view.points.shape == (256, 3) and view.normals.shape == (256, 3)
    # the estimated normals face the camera, as a robot orients them
    assert np.all(np.einsum("ij,ij->i", view.normals, view.camera - view.points) >= -1e-6)
    found = sample_candidates(view.points, view.normals, GRIPPER, rng, max_candidates=16)
    assert 0 < len(found) <= 16
    assert not GRIPPER.cloud_collisions(view.points, found.poses).any()
    rot = found.poses[:, :3, :3]
    np.testing.assert_allclose(
        rot.transpose(0, 2, 1) @ rot, np.broadcast_to(np.eye(3), rot.shape), atol=1e-9
    )
    # every candidate's closing axis lies in the friction cone of its (first) seen contact
    axis = found.poses[:, :3, 0]
    inward = -view.normals[found.pairs[:, 0]]
    assert np.all(np.einsum("ij,ij->i", axis, inward) >= np.cos(np.arctan(0.5)) - 1e-6)


def test_gripper_settings_that_cannot_grasp_are_refused():
    with pytest.raises(ValueError, match="opening must be > 0"):
        ParallelJawGripper.franka(opening=0.0)
    with pytest.raises(ValueError, match="scale must be > 0"):
        GRIPPER.scaled(-1.0)


# -- precision@k and the bootstrap ----------------------------------------------------------------


def test_precision_at_k_matches_a_sort_by_hand_and_skips_shapes_without_candidates():
    rng = np.random.default_rng(1)
    scores = rng.normal(size=(5, 12))
    success = rng.random((5, 12)) < 0.4
    mask = rng.random((5, 12)) < 0.8
    mask[3] = False  # no candidate at all
    mask[4, 3:] = False  # 3 candidates: precision@5 is over those 3
    metric = PrecisionAtK((1, 5))
    metric.update(torch.tensor(scores), torch.tensor(success), torch.tensor(mask))
    expected = []
    for s, ok, m in zip(scores, success, mask, strict=True):
        if not m.any():
            continue
        ranked = ok[m][np.argsort(-s[m], kind="stable")]
        expected.append([ranked[:1].mean(), ranked[:5].mean()])
    np.testing.assert_allclose(metric.compute().numpy(), np.mean(expected, axis=0))
    assert np.isnan(metric.per_shape()[3]).all()


def test_precision_at_k_orders_equal_scores_by_the_tiebreak_not_by_the_slots():
    scores = torch.zeros(1, 4)  # a ranker that cannot tell the candidates apart
    success = torch.tensor([[True, False, False, False]])
    mask = torch.ones(1, 4, dtype=torch.bool)
    by_slot = PrecisionAtK((1,))
    by_slot.update(scores, success, mask)
    assert float(by_slot.compute()) == 1.0  # the first slot wins every tie
    shuffled = PrecisionAtK((1,))
    shuffled.update(scores, success, mask, tiebreak=torch.tensor([[0.1, 0.9, 0.5, 0.3]]))
    assert float(shuffled.compute()) == 0.0  # slot 1 is first among the equals
    # a real difference in scores is never overturned by the tiebreak
    scored = PrecisionAtK((1,))
    scored.update(torch.tensor([[1.0, 0, 0, 0]]), success, mask, tiebreak=torch.ones(1, 4))
    assert float(scored.compute()) == 1.0


def test_paired_bootstrap_brackets_the_mean_difference_and_is_zero_for_equal_methods():
    rng = np.random.default_rng(2)
    a = rng.random(200)
    mean, low, high = paired_bootstrap(a + 0.1, a)
    assert mean == pytest.approx(0.1) and low == pytest.approx(0.1) and high == pytest.approx(0.1)
    b = rng.random(200)
    mean, low, high = paired_bootstrap(a, b)
    assert low < mean < high and mean == pytest.approx(float(np.mean(a - b)))


# -- ACRONYM --------------------------------------------------------------------------------------


def test_acronym_files_are_read_and_normalised_with_their_grasps(tmp_path: Path):
    from zoo.systems.pregrasp.acronym import normalize_acronym, read_acronym

    grasps = read_acronym(write_acronym(tmp_path, "Mug"))
    assert grasps.category == "Mug" and grasps.transforms.shape == (6, 4, 4)
    assert grasps.success.tolist() == [True] * 3 + [False] * 3
    mesh, poses, factor = normalize_acronym(grasps, tmp_path)
    assert factor == pytest.approx(0.9 / 0.12)  # the longest side, 0.12 m, becomes 0.9
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(poses[:, :3, :3], grasps.transforms[:, :3, :3])
    gripper = ParallelJawGripper.franka().scaled(factor)
    pad_centre = poses[0, :3, 3] + gripper.pad_depth * poses[0, :3, 2]
    np.testing.assert_allclose(pad_centre, [0.0, 0.0, 0.04 * factor], atol=1e-9)
    judged = judge_grasps(OccupancyOracle(mesh), *mass_properties(mesh), gripper, poses, factor)
    assert judged.success.tolist() == [True] * 3 + [False] * 3  # zoo's force closure agrees


def test_an_h5_file_without_an_acronym_key_names_the_key(tmp_path: Path):
    from zoo.systems.pregrasp.acronym import read_acronym

    path = write_acronym(tmp_path, "Bowl", drop="grasps/qualities/flex/object_in_gripper")
    with pytest.raises(UsageError, match="lacks the key 'grasps/qualities/flex/object_in_gripper'"):
        read_acronym(path)


def test_the_acronym_datamodule_labels_views_with_the_files_grasps(tmp_path: Path):
    from zoo.systems.pregrasp.acronym import AcronymDataModule

    files = write_acronym_set(tmp_path)
    data = AcronymDataModule(
        str(files / "*.h5"), str(tmp_path), val_fraction=0.34,
        heldout_family="Can", candidates=4, view_points=64, view_resolution=24,
        prepare_workers=1,
    )  # fmt: skip
    data.setup()
    # 3 objects outside the held-out Can: one each for val, test (as many as val) and train
    sizes = {s: len(v) for s, v in data.splits.items()}
    assert sizes == {"train": 1, "val": 1, "test": 1, "ood_val": 1}
    assert data.families == ["Bowl", "Can", "Mug"]
    train = data.split("train").arrays
    assert train["poses"].shape[1:] == (4, 4, 4) and train["mask"].all()
    # two flex successes and two failures a file (balanced), labelled as the file says
    assert (train["success"].sum(axis=1) == 2).all()
    np.testing.assert_allclose(train["scale"], 0.9 / 0.12)  # the gripper scaled with the mesh
    batch = next(iter(data.val_dataloader()))
    assert batch["poses"].shape == (1, 4, 4, 4) and batch["cloud"].shape == (1, 64, 3)


# -- the experiment at a tiny size ----------------------------------------------------------------


def test_the_sweeps_rows_are_the_stages_the_experiment_fits():
    from zoo.recipe import load_recipe
    from zoo.sweep import load_sweep

    sweep = load_sweep("recipes/sweeps/seed001_grasps.yaml")
    top = load_recipe("recipes/grasp_finetune_generated.yaml")
    expected = [top.requires["pretrained"].hash, top.hash, top.requires["control"].hash]
    assert [r.hash for r in sweep.recipes] == expected
    # the LDM trained on the grasp model's shapes only: the same data node
    ldm_data = top.requires["ldm"].cfg["data"]
    for key in ("n_shapes", "val_fraction", "heldout_family", "n_heldout", "seed", "margin"):
        assert ldm_data.get(key) == top.cfg["data"].get(key), key  # absent: the same defaults


@pytest.mark.parametrize(
    "override, message",
    [("data.opening_m=0", "data.opening_m must be > 0"), ("task.ks=[0,5]", "task.ks must be >= 1")],
)
def test_an_opening_or_k_that_cannot_grasp_is_refused_in_one_line_with_nothing_written(
    zoo_home: Path, override: str, message: str
):
    result = zoo_in_process("fit", "recipes/grasp_net.yaml", override)
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not list((zoo_home / "runs").glob("*/*"))
    assert not (zoo_home / "cache").exists()


def test_an_acronym_file_without_a_key_stops_the_fit_in_one_line(zoo_home: Path, tmp_path: Path):
    files = write_acronym_set(tmp_path)
    write_acronym(tmp_path, "Cup", ident="f" * 32, drop="object/scale")
    result = zoo_in_process(
        "fit", "recipes/grasp_net_acronym.yaml", f"data.files={files}/*.h5",
        f"data.mesh_root={tmp_path}", *tiny("recipes/grasp_net_acronym.yaml"),
    )  # fmt: skip
    assert result.returncode == 2
    last = result.stderr.strip().splitlines()[-1]  # after the stage's and the bar's lines
    assert last.startswith("zoo: error: ") and "lacks the key 'object/scale'" in last
    assert result.stderr.count("zoo: error") == 1
    assert not list((zoo_home / "runs").glob("*/*"))


@pytest.fixture(scope="module")
def experiment(module_home: Path, shared_cache: Path) -> dict:
    """The tiny experiment, fitted once (in this process) for this module's tests: the LDM
    chain, the pretrained model, the control, the generated shapes and the fine-tuned model."""
    with pytest.MonkeyPatch.context() as env:
        env.setenv("ZOO_HOME", str(module_home))
        env.setenv("ZOO_CACHE", str(shared_cache))
        env.setenv("WANDB_MODE", "offline")
        env.chdir(REPO)
        result = zoo_in_process(
            "fit", "recipes/grasp_finetune_generated.yaml",
            *tiny("recipes/grasp_finetune_generated.yaml", pictures=False),
        )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    (metrics,) = (module_home / "runs" / "grasp_finetune_generated").glob("*/metrics.json")
    return {
        "metrics": json.loads(metrics.read_text()),
        "out": result.stdout,
        "home": module_home,
        "cache": shared_cache,
    }


def test_the_experiment_prints_precision_at_k_of_every_model_with_paired_intervals(experiment):
    m = experiment["metrics"]["metrics"]
    for split in ("test", "ood_test"):
        for row in ("model", "pretrained", "control", "random", "points", "oracle"):
            for k in (1, 5, 10):
                assert 0.0 <= m[f"{split}/{row}/p_at_{k}"] <= 1.0
        # the oracle ranks the successes first: no ranker does better
        assert m[f"{split}/oracle/p_at_1"] >= m[f"{split}/model/p_at_1"]
        for stage in ("pretrained", "control"):
            key = f"{split}_difference/model_vs_{stage}/p_at_5"
            assert m[f"{key}_low"] <= m[key] <= m[f"{key}_high"]
            diff = m[f"{split}/model/p_at_5"] - m[f"{split}/{stage}/p_at_5"]
            assert m[key] == pytest.approx(diff, abs=1e-6)
    assert "test_difference:" in experiment["out"] and "model_vs_control" in experiment["out"]


def test_the_fine_tuning_starts_from_the_pretrained_weights_and_moves_away(experiment):
    from zoo.checkpoint import load

    runs = experiment["home"] / "runs"
    (pre,) = (runs / "grasp_net").glob("*/checkpoints/best.ckpt")
    (tuned,) = (runs / "grasp_finetune_generated").glob("*/checkpoints/best.ckpt")
    pretrained, task = load(pre), load(tuned)
    before = [p.clone() for p in task.evaluator.parameters()]
    task.compare_with, task.generator_stage = [], None  # the init alone
    task.use_requirements({"pretrained": pre})
    for mine, theirs in zip(
        task.evaluator.parameters(), pretrained.evaluator.parameters(), strict=True
    ):
        assert torch.equal(mine, theirs)
    assert any(
        not torch.equal(b, p)
        for b, p in zip(before, pretrained.evaluator.parameters(), strict=True)
    )


def test_the_generated_shapes_are_a_cached_stage_of_their_own(experiment):
    cache = experiment["cache"]
    # the session shares its cache: other tests fit the experiment at tiny size too (another
    # LDM's checkpoint is another entry), so every entry of these settings is checked
    entries = list((cache / "generated").glob("*-n3-g2-s2-b2-seed0"))
    assert entries
    for entry in entries:
        meta = json.loads((entry / "meta.json").read_text())
        assert meta["counts"] == {"shapes": 3} and meta["seconds"] >= 0
        labelled = list((cache / "grasp_views").glob(f"{entry.name}-*"))
        assert labelled and all((folder / "generated.npz").is_file() for folder in labelled)


def test_zoo_sample_writes_the_top_k_grasps_on_a_mesh_file(experiment, shared, tmp_path: Path):
    home = experiment["home"]
    (ckpt,) = (home / "runs" / "grasp_finetune_generated").glob("*/checkpoints/best.ckpt")
    mesh = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.3, 0.5, 0.8)).export(mesh)
    out = tmp_path / "out"
    result = zoo_at(
        home, "sample", str(ckpt), "--mesh", str(mesh), "--top-k", "3", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    record = json.loads((out / "box_grasps.json").read_text())
    assert 1 <= len(record["grasps"]) <= 3
    scores = [g["score"] for g in record["grasps"]]
    assert scores == sorted(scores, reverse=True)
    pose = np.array(record["grasps"][0]["pose"])
    assert pose.shape == (4, 4) and np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-5)
    assert (out / "box_grasps.png").stat().st_size > 0

    bad_out = tmp_path / "refused"
    result = zoo_at(
        home, "sample", str(ckpt), "--mesh", str(mesh), "--top-k", "0", "--out", str(bad_out)
    )
    assert result.returncode == 2 and "--top-k must be at least 1" in result.stderr
    assert not bad_out.exists()

    open_mesh = tmp_path / "open.obj"
    box = trimesh.creation.box()
    trimesh.Trimesh(box.vertices, box.faces[:-2]).export(open_mesh)
    result = zoo_at(home, "sample", str(ckpt), "--mesh", str(open_mesh), "--out", str(bad_out))
    assert result.returncode == 2 and "not watertight" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not bad_out.exists()


def test_a_fit_draws_the_models_top_grasps_on_test_meshes(zoo_home: Path):
    result = zoo_in_process("fit", "recipes/grasp_net.yaml", *tiny("recipes/grasp_net.yaml"),
                            "task.pictures=2")  # fmt: skip
    assert result.returncode == 0, result.stderr
    pictures = sorted((zoo_home / "runs" / "grasp_net").glob("*/pictures/grasps_test_*.png"))
    assert [p.name for p in pictures] == ["grasps_test_0000.png", "grasps_test_0001.png"]
    assert "model" in result.stdout and "oracle" in result.stdout
