"""Procedural robot video, ``datamodule/robot_video``: a stand-in for the visual-prediction
paper's DROID episodes.

Episodes of the table scene of :mod:`zoo.systems.world_model.tabletop` (a 3-joint planar arm with a
gripper pushing, grasping and dragging 2-3 coloured blocks under scripted policies with noise),
filmed by the cameras of :mod:`zoo.systems.world_model.tabletop_render` (a fixed ``exterior`` view
and a ``wrist`` view that turns with the gripper). Per step, the action is ``(dq1, dq2, dq3,
grip)``: three joint velocities (radians a step) and the gripper command (1 closed).

Splits by episode: ``train``, ``val`` and ``test`` (``n_test`` episodes, as many as val by
default) share the block colours of :data:`~zoo.systems.world_model.tabletop.TRAIN_COLOURS`; the
``n_heldout`` held-out episodes' blocks have the colours of
:data:`~zoo.systems.world_model.tabletop.HELDOUT_COLOURS`, never seen in training, half of them in
``ood_val`` (the episodes the held-out split had before test splits) and half in ``ood_test``
(fresh ones). Episode ``i`` of a split draws its random numbers from ``(seed, stream, i)``, one
stream a split (:data:`SPLIT_CODES`), so no episode is in two splits. ``best.ckpt`` is chosen on
val; ``zoo fit`` reports test and ood_test.

Stored in zoo's cache (:mod:`zoo.data.cache`) under ``$ZOO_CACHE/data/<data-hash>/``, one
``<split>.npz`` a split:

=================  ======================  ==========================================
key                shape, dtype            meaning
=================  ======================  ==========================================
frames_<camera>    (N, 3, S, S) uint8      each step's frame from each stored camera
actions            (N, 4) float32          the action taken at that frame
offsets            (E + 1,) int64          episode ``e`` is rows ``offsets[e]:offsets[e+1]``
policy             (E,) int8               index into ``zoo.systems.world_model.tabletop.POLICIES``
=================  ======================  ==========================================
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from zoo.data.cache import CacheWriter
from zoo.data.split_data import check_test_size, check_val_split, data_config, ood_half_size
from zoo.errors import RecipeError
from zoo.registry import DATAMODULES
from zoo.systems.world_model.tabletop import (
    HELDOUT_COLOURS,
    POLICIES,
    TRAIN_COLOURS,
    simulate_episode,
)
from zoo.systems.world_model.tabletop_render import CAMERAS, render_episode
from zoo.systems.world_model.video_episodes import EpisodeSplit, VideoDataModule

log = logging.getLogger("zoo")

FORMAT_VERSION = 1
#: each split's seed stream (the second number of an episode's seed); ood_val keeps the held-out
#: split's stream, so its episodes are the ones that split began with
SPLIT_CODES = {"train": 0, "val": 1, "ood_val": 2, "test": 5, "ood_test": 6}
#: the splits whose blocks have the held-out colours
HELDOUT_SPLITS = ("ood_val", "ood_test")


def episode_arrays(job: tuple[int, str, int, int, int, tuple[str, ...], int]) -> dict[str, Any]:
    """One episode's frames and actions (a worker's job: seed, split, index, steps, blocks,
    cameras, frame size). ``steps`` actions lead to ``steps + 1`` states; the last state is
    dropped, so that every frame kept has its action."""
    seed, split, index, steps, n_blocks, cameras, size = job
    colours = tuple(HELDOUT_COLOURS if split in HELDOUT_SPLITS else TRAIN_COLOURS)
    blocks = min(n_blocks, len(colours))
    episode = simulate_episode((seed, SPLIT_CODES[split], index), steps, colours, blocks)
    frames = render_episode(episode.states[:steps], cameras, size)
    return {
        "frames": frames,
        "actions": episode.actions[:steps],
        "policy": POLICIES.index(episode.policy),
    }


@DATAMODULES.register("robot_video")
class RobotVideoDataModule(VideoDataModule):
    """Procedural robot video (module docstring).

    Args:
        n_episodes: episodes of train + val.
        val_fraction: share of them in val.
        n_test: episodes of test, the training colours (``null``: as many as val; never fewer).
        n_heldout: episodes with blocks of unseen colours, half in ood_val, half in ood_test
            (0: none).
        steps: frames (and actions) an episode.
        max_blocks: blocks on the table (2 or 3; each episode draws 2 to ``max_blocks``).
        cameras: cameras rendered and stored (``exterior``, ``wrist``).
        camera: the camera the model sees (one of ``cameras``).
        frame_size: image side in pixels.
        context_frames: ``K``, past frames of a window.
        horizon: frames of an evaluation rollout (the task sets it).
        seed: seed of the episodes.
        batch_size: windows per batch.
        num_workers: DataLoader worker processes.
        prepare_workers: processes that render (``null``: one per core).
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "n_episodes=6",
        "n_heldout=2",
        "val_fraction=0.34",
        "steps=12",
        "batch_size=4",
    )

    action_dim = 4
    #: 2: the test, ood_val and ood_test splits (before: val and the held-out episodes whole)
    generator_version = 2
    cache_name = "robot_video"
    format_version = FORMAT_VERSION

    def __init__(
        self,
        n_episodes: int = 240,
        val_fraction: float = 0.1,
        n_test: int | None = None,
        n_heldout: int = 24,
        steps: int = 40,
        max_blocks: int = 3,
        cameras: tuple[str, ...] = ("wrist", "exterior"),
        camera: str = "wrist",
        frame_size: int = 64,
        context_frames: int = 5,
        horizon: int = 10,
        seed: int = 0,
        batch_size: int = 32,
        num_workers: int = 0,
        prepare_workers: int | None = None,
    ) -> None:
        super().__init__(context_frames, horizon, batch_size, num_workers, seed)
        unknown = [c for c in cameras if c not in CAMERAS]
        if unknown or not cameras:
            raise RecipeError(f"data.cameras {list(cameras)}: the cameras are {list(CAMERAS)}")
        if camera not in cameras:
            raise RecipeError(
                f"data.camera {camera!r} is not among the stored data.cameras {list(cameras)}"
            )
        n_val = check_val_split(n_episodes, val_fraction, "data.n_episodes", "episode")
        if not 2 <= max_blocks <= 3:
            raise RecipeError(f"data.max_blocks must be 2 or 3, got {max_blocks}")
        if steps < context_frames + 2:
            raise RecipeError(
                f"data.steps={steps} is too short for data.context_frames={context_frames}: an "
                "episode needs context_frames + 2 steps at least"
            )
        if frame_size < 8:
            raise RecipeError(f"data.frame_size must be at least 8, got {frame_size}")
        loader_only = ("batch_size", "num_workers", "prepare_workers", "horizon", "camera")
        self.config = data_config(RobotVideoDataModule, locals(), loader_only)
        self.config["cameras"] = list(cameras)
        self.n_val = n_val
        self.n_test = check_test_size(n_test, n_val)
        self.camera = camera
        self.frame_size = frame_size
        self.prepare_workers = prepare_workers
        self._cameras_of: dict[str, dict[str, np.ndarray]] = {}

    def _counts(self) -> dict[str, int]:
        c = self.config
        counts = {"train": c["n_episodes"] - self.n_val, "val": self.n_val, "test": self.n_test}
        if c["n_heldout"]:
            half = ood_half_size(c["n_heldout"])
            counts.update(ood_val=half, ood_test=half)
        return counts

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        c = self.config
        counts = self._counts()
        jobs = [
            (c["seed"], split, i, c["steps"], self._blocks(split, i), tuple(c["cameras"]),
             c["frame_size"])
            for split, n in counts.items()
            for i in range(n)
        ]  # fmt: skip
        log.info("data: rendering %d robot episodes into %s", len(jobs), self.cache.folder)
        results = self.prepare_map(
            episode_arrays, jobs, "simulating and rendering episodes", "episode", progress, 16
        )
        for split, n in counts.items():
            records = [next(results) for _ in range(n)]
            arrays: dict[str, np.ndarray] = {
                f"frames_{camera}": np.concatenate([r["frames"][j] for r in records])
                for j, camera in enumerate(c["cameras"])
            }
            arrays["actions"] = np.concatenate([r["actions"] for r in records])
            lengths = [len(r["actions"]) for r in records]
            arrays["offsets"] = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
            arrays["policy"] = np.asarray([r["policy"] for r in records], dtype=np.int8)
            writer.write_arrays(f"{split}.npz", arrays)
        writer.meta = {"config": c, "counts": counts}

    def _blocks(self, split: str, index: int) -> int:
        """Blocks of episode ``index`` of ``split``: 2 to ``max_blocks``, alternating."""
        return 2 + (index % (self.config["max_blocks"] - 1))

    def _split_of(
        self, split: str, arrays: dict[str, np.ndarray], count: int
    ) -> EpisodeSplit | None:
        key = f"frames_{self.camera}"
        if key not in arrays or len(arrays.get("offsets", ())) != count + 1:
            return None
        self._cameras_of[split] = {
            k.removeprefix("frames_"): v for k, v in arrays.items() if k.startswith("frames_")
        }
        return EpisodeSplit(arrays[key], arrays["actions"], arrays["offsets"])

    def preview_cameras(self, split: EpisodeSplit, episode: int) -> dict[str, np.ndarray]:
        name = next(n for n, s in self.splits.items() if s is split)
        a, b = split.offsets[episode], split.offsets[episode + 1]
        return {camera: frames[a:b] for camera, frames in self._cameras_of[name].items()}
