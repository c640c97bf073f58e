"""The procedural robot video of world model: the arm's physics, the cameras, the splits."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_zoo

from zoo.errors import RecipeError
from zoo.systems.world_model import tabletop as tt
from zoo.systems.world_model.robot_video import RobotVideoDataModule, episode_arrays
from zoo.systems.world_model.tabletop_render import render

TINY = {"n_episodes": 6, "n_heldout": 2, "val_fraction": 0.34, "steps": 12, "batch_size": 4}


def scene(q=(1.5, 0.3, -0.2), blocks=((0.3, 0.2, 0.0),), held=-1, opening=tt.OPEN, grip=0.0):
    return tt.SceneState(
        np.asarray(q, dtype=float), opening, np.asarray(blocks, dtype=float),
        np.zeros(len(blocks), dtype=np.int64), held, grip,
    )  # fmt: skip


def test_joint_velocities_move_the_joints_and_the_jacobian_is_the_derivative():
    state = scene()
    moved = tt.step(state, np.array([0.05, -0.02, 0.01, 0.0]))
    np.testing.assert_allclose(moved.q, state.q + [0.05, -0.02, 0.01])
    eps = 1e-6
    numeric = np.stack(
        [
            np.array([*tt.gripper_pose(state.q + eps * np.eye(3)[j])[0], sum(state.q + eps * np.eye(3)[j])])
            - np.array([*tt.gripper_pose(state.q)[0], sum(state.q)])
            for j in range(3)
        ],
        axis=1,
    ) / eps  # fmt: skip
    np.testing.assert_allclose(tt.jacobian(state.q), numeric, atol=1e-4)


def test_a_closed_gripper_grasps_and_carries_a_block():
    grasp, _ = tt.gripper_pose(np.array([1.5, 0.3, -0.2]))
    state = scene(blocks=[(*grasp, 0.0)])
    state = tt.step(state, np.array([0.0, 0.0, 0.0, 1.0]))  # close on it
    assert state.held == 0
    carried = tt.step(state, np.array([0.08, 0.0, 0.0, 1.0]))
    offset_before = state.blocks[0, :2] - tt.gripper_pose(state.q)[0]
    offset_after = carried.blocks[0, :2] - tt.gripper_pose(carried.q)[0]
    assert np.linalg.norm(carried.blocks[0, :2] - state.blocks[0, :2]) > 0.05
    assert np.linalg.norm(offset_after) == pytest.approx(np.linalg.norm(offset_before), abs=1e-9)
    released = tt.step(carried, np.array([0.08, 0.0, 0.0, 0.0]))
    assert released.held == -1
    np.testing.assert_allclose(released.blocks[0], carried.blocks[0])  # left where it was


def test_an_open_gripper_passes_over_blocks_and_a_closed_one_pushes_them():
    grasp, _ = tt.gripper_pose(np.array([1.5, 0.3, -0.2]))
    near = (grasp[0] + 0.1, grasp[1], 0.0)  # touching the pusher, out of grasp reach
    open_state = tt.step(scene(blocks=[near]), np.zeros(4))
    np.testing.assert_allclose(open_state.blocks[0], near)
    pushed = tt.step(scene(blocks=[near], opening=tt.CLOSED, grip=1.0), np.array([0, 0, 0, 1.0]))
    assert pushed.held == -1
    gap = np.linalg.norm(pushed.blocks[0, :2] - tt.gripper_pose(pushed.q)[0])
    assert gap == pytest.approx(tt.PUSH_RADIUS + tt.BLOCK_SIZE / 2)


def test_episodes_are_reproducible_and_their_actions_are_applied():
    a = tt.simulate_episode((0, 0, 3), 20, tuple(tt.TRAIN_COLOURS), 3)
    b = tt.simulate_episode((0, 0, 3), 20, tuple(tt.TRAIN_COLOURS), 3)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.actions.shape == (20, 4) and len(a.states) == 21
    assert np.abs(a.actions[:, :3]).max() <= tt.MAX_JOINT_SPEED + 1e-6
    for s0, s1, action in zip(a.states[:-1], a.states[1:], a.actions, strict=True):
        limits = np.asarray(tt.JOINT_LIMITS)
        np.testing.assert_allclose(
            s1.q, np.clip(s0.q + action[:3], limits[:, 0], limits[:, 1]), atol=1e-6
        )


def test_the_wrist_camera_turns_with_the_gripper_and_the_exterior_one_stays():
    first = scene(q=(1.5, 0.3, -0.2))
    turned = scene(q=(1.2, 0.9, -0.5))
    wrist_a, wrist_b = render(first, "wrist"), render(turned, "wrist")
    # the gripper's palm sits at the same pixels of the wrist view, whatever the pose
    palm = (slice(37, 40), slice(26, 38))
    np.testing.assert_array_equal(wrist_a[palm], wrist_b[palm])
    assert np.abs(wrist_a.astype(int) - wrist_b).mean() > 10  # the table moved under it
    # a block's centre on the exterior view: the fixed camera maps table points to pixels
    block = scene(blocks=[(0.4, 0.3, 0.0)], q=(0.5, -0.5, 0.0))
    image = render(block, "exterior")
    from zoo.systems.world_model.tabletop_render import EXTERIOR_CENTRE, EXTERIOR_HALF_WIDTH

    col = int((0.4 - EXTERIOR_CENTRE[0] + EXTERIOR_HALF_WIDTH) / (2 * EXTERIOR_HALF_WIDTH) * 64)
    row = int((EXTERIOR_HALF_WIDTH - (0.3 - EXTERIOR_CENTRE[1])) / (2 * EXTERIOR_HALF_WIDTH) * 64)
    red = np.round(np.asarray(tt.COLOURS["red"]) * 255)
    np.testing.assert_allclose(image[row, col], red, atol=1)


def has_colour(frames: np.ndarray, name: str) -> bool:
    rgb = np.round(np.asarray(tt.COLOURS[name]) * 255).astype(np.uint8)
    return bool((frames.transpose(0, 2, 3, 1) == rgb).all(axis=-1).any())


def test_ood_blocks_have_colours_never_seen_in_training():
    data = RobotVideoDataModule(**TINY, camera="exterior")
    data.setup()
    sizes = {s: len(v) for s, v in data.splits.items()}
    # test as large as val; the 2 held-out episodes halved
    assert sizes == {"train": 4, "val": 2, "test": 2, "ood_val": 1, "ood_test": 1}
    for name in tt.HELDOUT_COLOURS:
        for split in ("train", "val", "test"):
            assert not has_colour(data.splits[split].frames, name), split
    for split in ("ood_val", "ood_test"):
        assert any(has_colour(data.splits[split].frames, n) for n in tt.HELDOUT_COLOURS)
    assert any(has_colour(data.splits["test"].frames, n) for n in tt.TRAIN_COLOURS)


def test_no_episode_is_in_two_splits_and_ood_val_keeps_the_old_heldout_episodes():
    data = RobotVideoDataModule(**TINY, camera="exterior")
    data.setup()
    first_frames = {
        split: [v.episode(e)[0][1].tobytes() for e in range(v.n_episodes)]
        for split, v in data.splits.items()
    }
    every = [f for frames in first_frames.values() for f in frames]
    assert len(set(every)) == len(every)  # the arm's second frame differs in every episode
    # ood_val's episode is the one the held-out split began with: stream 2, index 0
    episode = episode_arrays((0, "ood_val", 0, 12, 2, ("exterior",), 64))
    np.testing.assert_array_equal(data.splits["ood_val"].episode(0)[0], episode["frames"][0])


def test_a_test_split_smaller_than_val_is_refused():
    with pytest.raises(RecipeError, match="n_test=1 is smaller than the val split"):
        RobotVideoDataModule(**TINY, n_test=1)


def test_windows_and_rollouts_are_the_stored_frames_in_order():
    data = RobotVideoDataModule(**TINY)
    data.setup()
    split = data.splits["train"]
    windows = data.dataset("train")
    assert len(windows) == 4 * (12 - 5)
    episode, start = windows.windows[9]
    item = windows[(3, 9)]  # the training sampler's (epoch, index) key
    frames, actions = split.episode(int(episode))
    np.testing.assert_array_equal(
        (item["context"].numpy() * 255).round(), frames[start : start + 5]
    )
    np.testing.assert_array_equal((item["target"].numpy() * 255).round(), frames[start + 5])
    np.testing.assert_array_equal(item["actions"].numpy(), actions[start : start + 5])
    data.horizon = 4
    rollout = data.rollouts("val")[1]
    frames, actions = data.splits["val"].episode(int(rollout["episode"]))
    s = int(rollout["start"])
    np.testing.assert_array_equal((rollout["future"].numpy() * 255).round(), frames[s + 5 : s + 9])
    np.testing.assert_array_equal(rollout["actions"].numpy(), actions[s : s + 8])
    assert not np.array_equal(rollout["other_actions"].numpy(), rollout["actions"].numpy())


def test_settings_that_cannot_work_are_refused():
    with pytest.raises(RecipeError, match="not among the stored data.cameras"):
        RobotVideoDataModule(**TINY, cameras=("exterior",), camera="wrist")
    with pytest.raises(RecipeError, match="too short"):
        RobotVideoDataModule(**{**TINY, "steps": 5})


def test_zoo_prepare_writes_a_preview_strip(zoo_home, tmp_path):
    picture = tmp_path / "preview.png"
    overrides = [f"data.{k}={v}" for k, v in TINY.items()]
    result = run_zoo(
        zoo_home, "prepare", "recipes/world_model_diff.yaml", *overrides, "--picture", str(picture)
    )
    assert result.returncode == 0, result.stderr
    assert "train 4 episodes, 48 steps" in result.stdout
    from PIL import Image

    assert Image.open(picture).size[0] > 500


def test_a_damaged_cache_entry_is_rendered_again():
    data = RobotVideoDataModule(**TINY)
    data.setup()
    first = data.splits["val"].frames.copy()
    (data.cache.folder / "val.npz").write_bytes(b"not an npz")
    again = RobotVideoDataModule(**TINY)
    with pytest.warns(UserWarning, match="broken"):
        again.setup()
    np.testing.assert_array_equal(again.splits["val"].frames, first)
