"""The LeRobot reader on datasets the tests write in both layouts, with each video codec."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import zoo_at
from lerobot_files import (
    ACTION,
    CAMERA,
    FPS,
    episode_actions,
    episode_frames,
    write_lerobot_dataset,
)

from zoo.errors import RecipeError, UsageError
from zoo.systems.world_model.lerobot import (
    LeRobotDataModule,
    list_episodes,
    read_episode,
    read_info,
    square_frame,
)

LENGTHS = [7, 9, 8, 10]


def episode_of(root, episode):
    info = read_info(root)
    chosen = {e.index: e for e in list_episodes(root, info, [CAMERA])}[episode]
    return read_episode(chosen, CAMERA, ACTION, 64, FPS)


@pytest.mark.parametrize("version", ["v3.0", "v2.1"])
def test_each_episode_reads_back_as_written(tmp_path, version):
    # v3.0, two episodes a file: episodes 1 and 3 start inside their mp4 (at 0.7 s and 0.8 s),
    # which has one keyframe only, so the reader must seek and decode up to the stretch
    root = write_lerobot_dataset(tmp_path / "ds", version, LENGTHS)
    for episode in (2, 1, 3):
        frames, actions = episode_of(root, episode)
        np.testing.assert_array_equal(actions, episode_actions(episode, LENGTHS[episode]))
        written = episode_frames(episode, LENGTHS[episode]).transpose(0, 3, 1, 2)
        assert frames.shape == written.shape
        # lossless H.264 up to the RGB <-> YUV rounding
        assert np.abs(frames.astype(int) - written).max() <= 3, episode


def test_v3_episodes_share_files_at_their_offsets(tmp_path):
    root = write_lerobot_dataset(tmp_path / "ds", "v3.0", LENGTHS, per_file=3)
    episodes = list_episodes(root, read_info(root), [CAMERA])
    assert [e.index for e in episodes] == [0, 1, 2, 3]
    assert episodes[1].data_file == episodes[2].data_file  # the first file holds 0, 1 and 2
    _, start, end = episodes[2].videos[CAMERA]
    assert start == pytest.approx((LENGTHS[0] + LENGTHS[1]) / FPS)
    assert end == pytest.approx(start + LENGTHS[2] / FPS)


@pytest.mark.parametrize("codec", ["libx265", "libsvtav1"])
def test_hevc_and_av1_videos_decode(tmp_path, codec):
    root = write_lerobot_dataset(tmp_path / "ds", "v3.0", LENGTHS[:3], codec=codec)
    frames, _ = episode_of(root, 2)
    written = episode_frames(2, LENGTHS[2]).transpose(0, 3, 1, 2)
    # lossy AV1 smears a little; the step's grey (12 levels apart) is still told apart
    assert np.abs(frames.astype(int) - written).mean() < 3
    assert (
        np.abs(frames[:, :, 48].mean(axis=(1, 2)) - written[:, :, 48].mean(axis=(1, 2))).max() < 6
    )


def test_datamodule_splits_by_episode_and_keeps_episode_ids(tmp_path):
    root = write_lerobot_dataset(tmp_path / "ds", "v2.1", [*LENGTHS, 8, 9])
    dm = LeRobotDataModule(
        root=str(root), camera=CAMERA, val_fraction=0.25, heldout_episodes=(3, 5), frame_size=32
    )
    dm.setup()
    ids = {s: sorted(v.episode_ids.tolist()) for s, v in dm.splits.items()}
    assert sorted(ids["ood_val"] + ids["ood_test"]) == [3, 5] and len(ids["ood_val"]) == 1
    # one permutation of the other four: val, then as many test, then train
    assert sorted(ids["train"] + ids["val"] + ids["test"]) == [0, 1, 2, 4]
    assert len(ids["val"]) == len(ids["test"]) == 1 and len(ids["train"]) == 2
    assert dm.action_dim == 4 and dm.frame_size == 32
    split, position = dm.episode_split(2)
    frames, actions = dm.splits[split].episode(position)
    np.testing.assert_array_equal(actions, episode_actions(2, LENGTHS[2]))
    assert frames.shape == (LENGTHS[2], 3, 32, 32)
    window = dm.dataset("train")[0]
    assert window["context"].shape == (5, 3, 32, 32) and window["actions"].shape == (5, 4)


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"heldout_episodes": (3,)}, "names 1 episode"),
        ({"n_test": 3}, "too few for a train split after 1 val and 3 test"),
    ],
)
def test_splits_that_cannot_be_made_are_refused(tmp_path, settings, message):
    root = write_lerobot_dataset(tmp_path / "ds", "v2.1", LENGTHS)
    dm = LeRobotDataModule(root=str(root), camera=CAMERA, val_fraction=0.25, **settings)
    with pytest.raises(RecipeError, match=message):
        dm.setup()


def test_a_wide_frame_is_centre_cropped_to_a_square():
    image = np.zeros((40, 80, 3), dtype=np.uint8)
    image[:, 20:60] = 200  # the centre square
    square = square_frame(image, 20)
    assert square.shape == (3, 20, 20)
    assert (square == 200).all()


def _fit(home, root, *extra):
    return zoo_at(
        home, "fit", "recipes/world_model_droid.yaml", f"data.root={root}",
        f"data.camera={CAMERA}", "task.action_dim=4", "trainer.max_steps=1", "logger=none", *extra,
    )  # fmt: skip


@pytest.mark.parametrize(
    "damage, expected",
    [
        ("no_info", "has no meta/info.json"),
        (
            "camera",
            "no camera 'observation.images.left'; its video keys are observation.images.wrist",
        ),
        ("action", "no action key 'joints'; its other keys are action, observation.state"),
        ("short_video", "frames from"),
    ],
)
def test_bad_datasets_are_one_line_exit_2_and_write_nothing(tmp_path, zoo_home, damage, expected):
    root = write_lerobot_dataset(
        tmp_path / "ds", "v3.0", LENGTHS, short_video=3 if damage == "short_video" else None
    )
    extra = []
    if damage == "no_info":
        (root / "meta" / "info.json").unlink()
    elif damage == "camera":
        extra = ["data.camera=observation.images.left"]
    elif damage == "action":
        extra = ["data.action=joints"]
    result = _fit(zoo_home, root, *extra)
    assert result.returncode == 2, result.stderr
    error = [line for line in result.stderr.splitlines() if "zoo: error" in line]
    assert len(error) == 1 and expected in error[0], result.stderr
    assert not list(zoo_home.rglob("*.ckpt")) and not list(zoo_home.rglob("recipe.yaml"))
    cache = Path(os.environ["ZOO_CACHE"])
    assert not list(cache.rglob("*.tmp-*")), "a half-written cache entry was left behind"


def test_read_info_refuses_an_unknown_version(tmp_path):
    root = write_lerobot_dataset(tmp_path / "ds", "v2.1", LENGTHS[:2])
    info = json.loads((root / "meta" / "info.json").read_text())
    info["codebase_version"] = "v1.6"
    (root / "meta" / "info.json").write_text(json.dumps(info))
    with pytest.raises(UsageError, match="codebase_version 'v1.6'"):
        read_info(root)
