"""Local LeRobot datasets, ``datamodule/lerobot``: the visual-prediction paper's DROID-100 and any
dataset in the LeRobot layout, read with pyarrow and PyAV (nothing is downloaded).

The layout (``meta/info.json``'s ``codebase_version``):

- **v3.0**: several episodes share each parquet file (``data_path``, formatted with
  ``chunk_index`` and ``file_index``) and each camera's mp4 (``video_path``, with
  ``video_key`` too). ``meta/episodes/chunk-*/file-*.parquet`` holds one row an episode:
  ``episode_index``, ``length``, ``data/chunk_index``, ``data/file_index`` and, per camera,
  ``videos/<key>/chunk_index``, ``videos/<key>/file_index``, ``videos/<key>/from_timestamp`` and
  ``videos/<key>/to_timestamp`` (the episode's stretch of the shared mp4).
- **v2.0 / v2.1**: one parquet and one mp4 per episode (``data_path`` and ``video_path``
  formatted with ``episode_chunk`` and ``episode_index``; ``chunks_size`` episodes a chunk),
  the episodes listed in ``meta/episodes.jsonl``.

A parquet row is a step: its ``episode_index`` and the action column; the frame of row ``t``
of an episode is the ``t``-th frame of its video stretch. Videos may be AV1, H.264 or HEVC
(whatever PyAV's FFmpeg decodes). Frames are centre-cropped to a square and resized to
``frame_size`` (PIL's bilinear filter) and kept in zoo's cache as in
:mod:`zoo.systems.world_model.robot_video`, keyed by the data node and the dataset files' sizes and
modification times (a changed file prepares the data again).
"""

from __future__ import annotations

import functools
import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from zoo.data.cache import CacheFolder, CacheWriter, folder_fingerprint
from zoo.data.split_data import check_test_size, data_config, ood_halves, versioned_key
from zoo.errors import RecipeError, UsageError
from zoo.paths import cache_root
from zoo.registry import DATAMODULES
from zoo.systems.world_model.video_episodes import EpisodeSplit, VideoDataModule

log = logging.getLogger("zoo")

FORMAT_VERSION = 1
VERSIONS = ("v2.0", "v2.1", "v3.0")


@dataclass
class LeRobotEpisode:
    """Where one episode's steps and frames lie.

    Attributes:
        index: the dataset's ``episode_index``.
        length: steps (parquet rows) of the episode.
        data_file: the parquet file holding its rows.
        videos: per camera key, ``(mp4 file, from_timestamp, to_timestamp)`` of its frames
            (``to_timestamp`` ``None``: to the end of the file).
    """

    index: int
    length: int
    data_file: Path
    videos: dict[str, tuple[Path, float, float | None]] = field(default_factory=dict)


def read_info(root: Path) -> dict[str, Any]:
    """``meta/info.json`` of the dataset at ``root``, checked for what zoo reads.

    Raises:
        UsageError: no such file, not JSON, an unknown ``codebase_version``, or no
            ``features`` / ``data_path``.
    """
    path = Path(root) / "meta" / "info.json"
    if not path.is_file():
        raise UsageError(
            f"{root} is not a LeRobot dataset: it has no meta/info.json (data.root names the "
            "folder that holds meta/, data/ and videos/)"
        )
    try:
        info = json.loads(path.read_text())
    except ValueError as exc:
        raise UsageError(f"{path} is not JSON: {exc}") from exc
    version = info.get("codebase_version")
    if version not in VERSIONS:
        raise UsageError(
            f"{path}: codebase_version {version!r}; zoo reads LeRobot datasets {', '.join(VERSIONS)}"
        )
    for key in ("features", "data_path", "fps"):
        if key not in info:
            raise UsageError(f"{path} lacks {key!r}")
    return info


def check_keys(info: dict[str, Any], cameras: list[str], action: str, root: Path) -> int:
    """Check that the dataset has the camera (video) keys and the action key; returns the
    action's width.

    Raises:
        UsageError: naming the keys the dataset has.
    """
    features = info["features"]
    videos = [k for k, v in features.items() if v.get("dtype") == "video"]
    for camera in cameras:
        if camera not in videos:
            raise UsageError(
                f"{root}: no camera {camera!r}; its video keys are {', '.join(videos) or 'none'} "
                "(set data.camera)"
            )
    vectors = [k for k, v in features.items() if v.get("dtype") not in ("video", "image")]
    if action not in features or action not in vectors:
        raise UsageError(
            f"{root}: no action key {action!r}; its other keys are {', '.join(vectors)} "
            "(set data.action)"
        )
    shape = features[action].get("shape") or [1]
    return int(np.prod(shape))


def list_episodes(root: Path, info: dict[str, Any], cameras: list[str]) -> list[LeRobotEpisode]:
    """Every episode of the dataset, in ``episode_index`` order, with its files."""
    root = Path(root)
    if info["codebase_version"] == "v3.0":
        return _episodes_v3(root, info, cameras)
    return _episodes_v2(root, info, cameras)


def _episodes_v3(root: Path, info: dict[str, Any], cameras: list[str]) -> list[LeRobotEpisode]:
    import pyarrow.parquet as pq

    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise UsageError(f"{root}: a v3.0 dataset with no meta/episodes/chunk-*/file-*.parquet")
    episodes = []
    for file in files:
        rows = pq.read_table(file).to_pylist()
        for row in rows:
            try:
                index, length = int(row["episode_index"]), int(row["length"])
                data = root / info["data_path"].format(
                    chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
                )
                videos = {}
                for key in cameras:
                    prefix = f"videos/{key}/"
                    video = root / info["video_path"].format(
                        video_key=key,
                        chunk_index=row[prefix + "chunk_index"],
                        file_index=row[prefix + "file_index"],
                    )
                    videos[key] = (
                        video,
                        float(row[prefix + "from_timestamp"]),
                        float(row[prefix + "to_timestamp"]),
                    )
            except KeyError as exc:
                raise UsageError(f"{file}: episode rows lack the column {exc}") from exc
            episodes.append(LeRobotEpisode(index, length, data, videos))
    return sorted(episodes, key=lambda e: e.index)


def _episodes_v2(root: Path, info: dict[str, Any], cameras: list[str]) -> list[LeRobotEpisode]:
    path = root / "meta" / "episodes.jsonl"
    if not path.is_file():
        raise UsageError(
            f"{root}: a {info['codebase_version']} dataset without meta/episodes.jsonl"
        )
    chunk_size = int(info.get("chunks_size", 1000))
    episodes = []
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            index, length = int(row["episode_index"]), int(row["length"])
        except (ValueError, KeyError) as exc:
            raise UsageError(f"{path}: a line without episode_index and length ({exc})") from exc
        names = {"episode_chunk": index // chunk_size, "episode_index": index}
        data = root / info["data_path"].format(**names)
        videos = {
            key: (root / info["video_path"].format(video_key=key, **names), 0.0, None)
            for key in cameras
        }
        episodes.append(LeRobotEpisode(index, length, data, videos))
    return sorted(episodes, key=lambda e: e.index)


@functools.lru_cache(maxsize=2)
def _data_table(path: Path, modified: int, action: str) -> Any:
    """The ``episode_index`` and ``action`` columns of a parquet file as of its modification
    time ``modified`` (v3.0 episodes share one: it is read once for all of them, the episodes
    being read in order)."""
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=["episode_index", action])


def read_actions(episode: LeRobotEpisode, action: str) -> np.ndarray:
    """The episode's actions ``(n, A)`` float32, from its parquet file's rows.

    Raises:
        UsageError: the file is missing, or holds another number of rows than ``length``.
    """
    import pyarrow.compute as pc

    if not episode.data_file.is_file():
        raise UsageError(f"episode {episode.index}: no data file {episode.data_file}")
    table = _data_table(episode.data_file, episode.data_file.stat().st_mtime_ns, action)
    rows = table.filter(pc.equal(table["episode_index"], episode.index))[action]
    values = np.asarray(rows.to_pylist(), dtype=np.float32)
    values = values.reshape(len(values), -1)
    if len(values) != episode.length:
        raise UsageError(
            f"episode {episode.index}: {episode.data_file} has {len(values)} rows, its metadata "
            f"says {episode.length}"
        )
    return values


def read_episode(
    episode: LeRobotEpisode, camera: str, action: str, size: int, fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """The episode's frames ``(n, 3, size, size)`` uint8 from ``camera`` and its actions
    ``(n, A)`` float32 (:func:`read_frames`, :func:`read_actions`)."""
    actions = read_actions(episode, action)
    video, start, end = episode.videos[camera]
    return read_frames(video, start, end, len(actions), size, fps), actions


def square_frame(image: np.ndarray, size: int) -> np.ndarray:
    """An ``(H, W, 3)`` uint8 image centre-cropped to a square and resized to ``(3, size,
    size)``."""
    from PIL import Image

    h, w = image.shape[:2]
    side = min(h, w)
    top, left = (h - side) // 2, (w - side) // 2
    crop = Image.fromarray(image[top : top + side, left : left + side])
    if side != size:
        crop = crop.resize((size, size), Image.Resampling.BILINEAR)
    return np.asarray(crop).transpose(2, 0, 1)


def read_frames(
    path: Path, start: float, end: float | None, count: int, size: int, fps: float
) -> np.ndarray:
    """``count`` frames ``(count, 3, size, size)`` uint8 of the video ``path`` from timestamp
    ``start`` on (the frames whose time lies in ``[start, end)``; ``end`` ``None``: to the end).

    Raises:
        UsageError: the file is missing or unreadable, or holds fewer frames than ``count``
            in that stretch.
    """
    import av

    if not Path(path).is_file():
        raise UsageError(f"no video file {path}")
    half_frame = 0.5 / fps
    frames: list[np.ndarray] = []
    first = None
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise UsageError(f"{path} has no video stream")
            stream = container.streams.video[0]
            if start > 0:  # to the keyframe at or before a second ahead of the stretch
                container.seek(int(max(0.0, start - 1.0) / stream.time_base), stream=stream)
            for i, frame in enumerate(container.decode(stream)):
                time = frame.time if frame.time is not None else i / fps
                if time < start - half_frame:
                    continue
                if (end is not None and time >= end - half_frame) or len(frames) == count:
                    break
                if first is None:
                    first = time
                frames.append(square_frame(frame.to_ndarray(format="rgb24"), size))
    except av.error.FFmpegError as exc:
        raise UsageError(f"cannot decode {path}: {exc}") from exc
    if first is not None and first > start + half_frame:
        raise UsageError(
            f"{path}: the first frame decoded for the stretch from {start:.3f} s is at "
            f"{first:.3f} s; the video's timestamps do not match the episode index"
        )
    if len(frames) < count:
        raise UsageError(
            f"{path} has {len(frames)} frames from {start:.3f} s, but its parquet index has "
            f"{count} steps for that episode"
        )
    return np.stack(frames)


@DATAMODULES.register("lerobot")
class LeRobotDataModule(VideoDataModule):
    """A local LeRobot dataset (module docstring), split by episode into train, val and test (one
    seeded permutation of the episodes outside ``heldout_episodes``, val first), and the held-out
    episodes halved into ood_val and ood_test (another permutation). ``best.ckpt`` is chosen on
    val; ``zoo fit`` reports test and ood_test.

    Args:
        root: the dataset's folder (``meta/``, ``data/``, ``videos/``).
        camera: the camera's feature key (e.g. ``observation.images.wrist_left``).
        action: the action's feature key (e.g. ``action``).
        frame_size: side of the square frames the model sees.
        val_fraction: share of the (non-held-out) episodes in val, drawn with ``seed``.
        n_test: episodes of test, drawn from the same ones (``null``: as many as val; never
            fewer).
        heldout_episodes: ``episode_index`` values kept out of training, half in ood_val, half in
            ood_test (empty: none; else at least 2).
        episodes: only these ``episode_index`` values (``null``: all).
        context_frames: ``K``, past frames of a window.
        horizon: frames of an evaluation rollout (the task sets it).
        seed: seed of the split and the training order.
        batch_size: windows per batch.
        num_workers: DataLoader worker processes.
    """

    #: recipe settings of this datamodule at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "batch_size=4",
        "val_fraction=0.25",
    )
    #: 2: the test, ood_val and ood_test splits (before: val and the held-out episodes whole)
    generator_version = 2

    def __init__(
        self,
        root: str,
        camera: str,
        action: str = "action",
        frame_size: int = 64,
        val_fraction: float = 0.1,
        n_test: int | None = None,
        heldout_episodes: tuple[int, ...] = (),
        episodes: tuple[int, ...] | None = None,
        context_frames: int = 5,
        horizon: int = 10,
        seed: int = 0,
        batch_size: int = 32,
        num_workers: int = 0,
    ) -> None:
        super().__init__(context_frames, horizon, batch_size, num_workers, seed)
        if not 0 < val_fraction < 1:
            raise RecipeError(f"data.val_fraction must lie in (0, 1), got {val_fraction}")
        self.root = Path(root).expanduser()
        self.info = read_info(self.root)
        self.action_dim = check_keys(self.info, [camera], action, self.root)
        shape = self.info["features"][camera].get("shape") or [0, 0, 3]
        self.channels = 3 if len(shape) < 3 else min(int(shape[-1]), 3) or 3
        loader_only = ("batch_size", "num_workers", "horizon")
        self.config = data_config(LeRobotDataModule, locals(), loader_only)
        self.config["root"] = str(self.root.resolve())
        self.config["heldout_episodes"] = [int(e) for e in heldout_episodes]
        self.config["episodes"] = None if episodes is None else [int(e) for e in episodes]
        self.camera = camera
        self.action = action
        self.frame_size = frame_size

    @property
    def cache(self) -> CacheFolder:
        node = {"name": "lerobot", **self.config, "files": folder_fingerprint(self.root)}
        key = versioned_key(node, self)
        return CacheFolder(cache_root("data") / key, FORMAT_VERSION)

    def split_episodes(self) -> dict[str, list[LeRobotEpisode]]:
        """The dataset's episodes by split (class docstring)."""
        c = self.config
        episodes = list_episodes(self.root, self.info, [self.camera])
        if c["episodes"] is not None:
            wanted = set(c["episodes"])
            missing = wanted - {e.index for e in episodes}
            if missing:
                raise UsageError(f"data.episodes: the dataset has no episode {sorted(missing)}")
            episodes = [e for e in episodes if e.index in wanted]
        missing = set(c["heldout_episodes"]) - {e.index for e in episodes}
        if missing:
            raise UsageError(f"data.heldout_episodes: the dataset has no episode {sorted(missing)}")
        heldout = [e for e in episodes if e.index in set(c["heldout_episodes"])]
        rest = [e for e in episodes if e.index not in set(c["heldout_episodes"])]
        order = np.random.default_rng(c["seed"]).permutation(len(rest))
        n_val = max(1, round(len(rest) * c["val_fraction"]))
        n_test = check_test_size(c["n_test"], n_val)
        if len(rest) - n_val - n_test < 1:
            raise RecipeError(
                f"{len(rest)} episodes outside the held-out ones: too few for a train split "
                f"after {n_val} val and {n_test} test ones; lower data.val_fraction or "
                "data.n_test, or name fewer data.heldout_episodes"
            )

        def by_index(positions: Iterable[int], pool: list[LeRobotEpisode]) -> list[LeRobotEpisode]:
            return sorted((pool[i] for i in positions), key=lambda e: e.index)

        splits = {
            "train": by_index(order[n_val + n_test :], rest),
            "val": by_index(order[:n_val], rest),
            "test": by_index(order[n_val : n_val + n_test], rest),
        }
        if heldout:
            if len(heldout) < 2:
                raise RecipeError(
                    f"data.heldout_episodes names {len(heldout)} episode: the held-out episodes "
                    "are halved into ood_val (settings are chosen on it) and ood_test (it is "
                    "reported); name at least 2"
                )
            ood_val, ood_test = ood_halves(len(heldout), c["seed"])
            splits["ood_val"] = by_index(ood_val, heldout)
            splits["ood_test"] = by_index(ood_test, heldout)
        return splits

    def _write(self, writer: CacheWriter, progress: bool = True) -> None:
        splits = self.split_episodes()
        fps = float(self.info["fps"])
        total = sum(len(v) for v in splits.values())
        log.info("data: decoding %d episodes of %s into %s", total, self.root, self.cache.folder)
        counts = {}
        with tqdm(
            total=total, desc="decoding episodes", unit="episode", disable=not progress
        ) as bar:
            for split, episodes in splits.items():
                frames, actions, lengths = [], [], []
                for episode in episodes:
                    video, acts = read_episode(
                        episode, self.camera, self.action, self.frame_size, fps
                    )
                    frames.append(video)
                    actions.append(acts)
                    lengths.append(len(acts))
                    bar.update()
                writer.write_arrays(
                    f"{split}.npz",
                    {
                        "frames": np.concatenate(frames),
                        "actions": np.concatenate(actions),
                        "offsets": np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
                        "episodes": np.asarray([e.index for e in episodes], dtype=np.int64),
                    },
                )
                counts[split] = len(episodes)
        writer.meta = {"config": self.config, "counts": counts}

    def _split_of(
        self, split: str, arrays: dict[str, np.ndarray], count: int
    ) -> EpisodeSplit | None:
        if len(arrays.get("episodes", ())) != count:
            return None
        return EpisodeSplit(
            arrays["frames"], arrays["actions"], arrays["offsets"], arrays["episodes"]
        )

    def episode_split(self, episode_index: int) -> tuple[str, int]:
        """``(split, position)`` of the dataset's episode ``episode_index``."""
        self.setup()
        for name, split in self.splits.items():
            hits = np.flatnonzero(split.episode_ids == episode_index)
            if len(hits):
                return name, int(hits[0])
        raise UsageError(f"no episode {episode_index} in {self.root}")
