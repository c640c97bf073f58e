"""Small LeRobot datasets written by the tests, in the v3.0 and v2.1 layouts (nothing is
downloaded): frames whose colours name their episode and step, so a reader's mistake shows."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

CAMERA = "observation.images.wrist"
ACTION = "action"
FPS = 10


def episode_frames(episode: int, length: int, height: int = 64, width: int = 64) -> np.ndarray:
    """``(length, H, W, 3)`` uint8: the top half's grey names the episode, the bottom half's
    the step (levels far apart, so that lossy video keeps them apart)."""
    frames = np.zeros((length, height, width, 3), dtype=np.uint8)
    for t in range(length):
        frames[t, : height // 2] = 30 + 40 * episode
        frames[t, height // 2 :] = 20 + 12 * t
    return frames


def episode_actions(episode: int, length: int, dim: int = 4) -> np.ndarray:
    """``(length, dim)`` float32 actions that name their episode and step."""
    t = np.arange(length, dtype=np.float32)[:, None]
    return (episode * 100 + t + np.arange(dim, dtype=np.float32)[None] / 10).astype(np.float32)


def write_video(path: Path, frames: np.ndarray, codec: str = "libx264") -> None:
    """Frames ``(n, H, W, 3)`` uint8 as an mp4, one frame every ``1 / FPS`` s from 0."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    options = {"libx264": {"crf": "0"}, "libx265": {"crf": "0", "x265-params": "log-level=none"},
               "libsvtav1": {"crf": "10", "preset": "12"}}[codec]  # fmt: skip
    pix_fmt = {"libx264": "yuv444p", "libx265": "yuv444p", "libsvtav1": "yuv420p"}[codec]
    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=FPS, options=options)
        stream.width, stream.height = frames.shape[2], frames.shape[1]
        stream.pix_fmt = pix_fmt
        stream.codec_context.gop_size = 100  # one keyframe: a stretch's start must be sought
        for image in frames:
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def _features(height: int, width: int, dim: int) -> dict:
    return {
        CAMERA: {"dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"]},
        ACTION: {"dtype": "float32", "shape": [dim], "names": None},
        "observation.state": {"dtype": "float32", "shape": [dim], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }  # fmt: skip


def _rows(episode: int, length: int, first_index: int, dim: int) -> dict[str, list]:
    actions = episode_actions(episode, length, dim)
    return {
        ACTION: [a.tolist() for a in actions],
        "observation.state": [(a * 0.5).tolist() for a in actions],
        "timestamp": [t / FPS for t in range(length)],
        "frame_index": list(range(length)),
        "episode_index": [episode] * length,
        "index": list(range(first_index, first_index + length)),
        "task_index": [0] * length,
    }


def _write_parquet(path: Path, columns: dict[str, list]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(columns), path)


def write_lerobot_dataset(
    root: Path,
    version: str,
    lengths: list[int],
    codec: str = "libx264",
    per_file: int = 2,
    size: tuple[int, int] = (64, 64),
    dim: int = 4,
    short_video: int | None = None,
) -> Path:
    """A dataset of ``len(lengths)`` episodes at ``root`` in the ``version`` layout (``v3.0``:
    ``per_file`` episodes a parquet and mp4 file; ``v2.1``: one each). ``short_video``: drop the
    last frame of that episode's video, as a broken dataset would."""
    height, width = size
    info = {
        "codebase_version": version,
        "robot_type": "test",
        "total_episodes": len(lengths),
        "total_frames": int(sum(lengths)),
        "fps": FPS,
        "features": _features(height, width, dim),
    }
    meta = root / "meta"
    meta.mkdir(parents=True, exist_ok=True)
    if version == "v3.0":
        info["data_path"] = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
        info["video_path"] = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
        records, first = [], 0
        for file_index, group in enumerate(range(0, len(lengths), per_file)):
            episodes = list(range(group, min(group + per_file, len(lengths))))
            columns: dict[str, list] = {}
            frames, clock = [], 0.0
            for e in episodes:
                rows = _rows(e, lengths[e], first, dim)
                for key, values in rows.items():
                    columns.setdefault(key, []).extend(values)
                video = episode_frames(e, lengths[e], height, width)
                if short_video == e:
                    video = video[:-1]
                frames.append(video)
                records.append({
                    "episode_index": e, "length": lengths[e], "tasks": ["push"],
                    "data/chunk_index": 0, "data/file_index": file_index,
                    "dataset_from_index": first, "dataset_to_index": first + lengths[e],
                    f"videos/{CAMERA}/chunk_index": 0, f"videos/{CAMERA}/file_index": file_index,
                    f"videos/{CAMERA}/from_timestamp": clock,
                    f"videos/{CAMERA}/to_timestamp": clock + lengths[e] / FPS,
                })  # fmt: skip
                clock += len(video) / FPS
                first += lengths[e]
            _write_parquet(
                root / info["data_path"].format(chunk_index=0, file_index=file_index), columns
            )
            write_video(
                root / info["video_path"].format(video_key=CAMERA, chunk_index=0, file_index=file_index),
                np.concatenate(frames), codec,
            )  # fmt: skip
        episodes_table = {k: [r[k] for r in records] for k in records[0]}
        _write_parquet(meta / "episodes" / "chunk-000" / "file-000.parquet", episodes_table)
    else:
        info["chunks_size"] = 1000
        info["data_path"] = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
        info["video_path"] = (
            "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
        )
        first, lines = 0, []
        for e, length in enumerate(lengths):
            names = {"episode_chunk": 0, "episode_index": e}
            _write_parquet(root / info["data_path"].format(**names), _rows(e, length, first, dim))
            video = episode_frames(e, length, height, width)
            if short_video == e:
                video = video[:-1]
            write_video(root / info["video_path"].format(video_key=CAMERA, **names), video, codec)
            lines.append(json.dumps({"episode_index": e, "tasks": ["push"], "length": length}))
            first += length
        (meta / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    (meta / "info.json").write_text(json.dumps(info, indent=2))
    return root
