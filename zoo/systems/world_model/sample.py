"""``zoo sample`` of a world model checkpoint: an autoregressive rollout from a val episode of
the checkpoint's own data, or from an episode of a local LeRobot dataset, written as a strip
(PNG) and a GIF."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import torch

from zoo.errors import UsageError
from zoo.registry import SAMPLERS
from zoo.systems.world_model import WorldModelTask
from zoo.systems.world_model.lerobot import check_keys, list_episodes, read_episode, read_info
from zoo.systems.world_model.video import write_rollout
from zoo.systems.world_model.video_episodes import RolloutDataset, frames_to_float
from zoo.tasks.sampler import Sampler


@dataclass
class RolloutSource:
    """Where a rollout starts: its first ``K`` frames, the actions, the true future (as many
    frames as the source has, up to the horizon) and a name for the files."""

    context: torch.Tensor  # (K, C, H, W) in [0, 1]
    actions: torch.Tensor  # (K + H - 1, A)
    future: torch.Tensor  # (H', C, H, W), H' <= H
    name: str
    split: str
    index: int


def _checked_horizon(task: WorldModelTask, horizon: int | None) -> int:
    horizon = task.horizon if horizon is None else horizon
    if horizon < 1:
        raise UsageError(f"--horizon must be at least 1, got {horizon}")
    return horizon


def val_rollout(task: WorldModelTask, index: int, horizon: int) -> RolloutSource:
    """Rollout ``index`` of the val split of the checkpoint's own data (the one evaluated, when
    ``horizon`` is the evaluation's: rollouts start every ``horizon`` steps)."""
    from zoo.recipe import Recipe
    from zoo.registry import DATAMODULES

    recipe = Recipe.from_yaml(task.recipe_yaml or "")
    datamodule = DATAMODULES.build(recipe.cfg["data"], "data")
    datamodule.setup()
    dataset = RolloutDataset(datamodule.splits["val"], task.context_frames, horizon)
    if not 0 <= index < len(dataset):
        raise UsageError(
            f"--val-index {index} is out of range: the val split has {len(dataset)} rollouts of "
            f"{horizon} frames"
        )
    item = dataset[index]
    name = f"val_{index:04d}_episode{int(item['episode'])}_step{int(item['start'])}"
    return RolloutSource(item["context"], item["actions"], item["future"], name, "val", index)


def lerobot_rollout(
    task: WorldModelTask,
    root: Path,
    episode: int,
    start: int,
    horizon: int,
    camera: str | None,
    action: str | None,
) -> RolloutSource:
    """A rollout from step ``start`` of ``episode`` of the LeRobot dataset at ``root``; the
    camera and action keys default to those of the checkpoint's own LeRobot data node."""
    from zoo.recipe import Recipe

    data = Recipe.from_yaml(task.recipe_yaml or "").cfg["data"]
    camera = camera or (data.get("camera") if data.get("name") == "lerobot" else None)
    action = action or (data.get("action", "action") if data.get("name") == "lerobot" else None)
    if camera is None or action is None:
        raise UsageError(
            "this model was not trained on a LeRobot dataset: name its keys with --camera KEY "
            "and --action KEY"
        )
    info = read_info(root)
    width = check_keys(info, [camera], action, root)
    if width != task.action_dim:
        raise UsageError(
            f"{root}'s {action!r} has {width} values; this model reads {task.action_dim}"
        )
    episodes = {e.index: e for e in list_episodes(root, info, [camera])}
    if episode not in episodes:
        raise UsageError(f"{root} has no episode {episode}; it has {len(episodes)} episodes")
    chosen = episodes[episode]
    k = task.context_frames
    if start < 0 or start + k + horizon - 1 > chosen.length:
        raise UsageError(
            f"episode {episode} has {chosen.length} steps: a rollout of {horizon} frames from "
            f"step {start} needs {start + k + horizon - 1}"
        )
    frames, actions = read_episode(chosen, camera, action, task.frame_size, float(info["fps"]))
    frames = frames_to_float(frames)
    return RolloutSource(
        frames[start : start + k],
        torch.from_numpy(actions[start : start + k + horizon - 1]),
        frames[start + k : start + k + horizon],
        f"episode{episode}_step{start}",
        "user",
        episode,
    )


def rollout_to_files(
    task: WorldModelTask,
    source: RolloutSource,
    horizon: int,
    out: Path,
    zero_actions: bool = False,
    guidance: float | None = None,
    steps: int | None = None,
) -> tuple[list[Path], list[float]]:
    """Roll the model out from ``source`` and write ``<out>/<name>.png`` and ``.gif``; returns
    the paths and the PSNR of every step that has a true frame."""
    from zoo.systems.world_model.evaluation import image_psnr

    device = task.device
    actions = source.actions[None].to(device)
    if zero_actions:
        actions = torch.zeros_like(actions)
    index = torch.tensor([source.index], device=device)
    context = source.context[None].to(device)
    predicted = task.rollout(context, actions, index, source.split, horizon, guidance, steps)[0]
    label = "zero actions" if zero_actions else task.row_name
    known = len(source.future)
    future = torch.cat(
        [source.future.to(device), predicted[known:].new_zeros(predicted[known:].shape)]
    )
    stem = out / (source.name + ("_zero_actions" if zero_actions else ""))
    paths = write_rollout(context[0, -1], future, {label: predicted}, stem)
    psnr = image_psnr(predicted[:known].cpu(), source.future[:known]).tolist()
    return paths, psnr


def sample_rollout(
    task: WorldModelTask,
    val_index: int | None,
    lerobot: Path | None,
    episode: int | None,
    start: int,
    horizon: int | None,
    out: Path,
    zero_actions: bool,
    guidance: float | None,
    steps: int | None,
    camera: str | None = None,
    action: str | None = None,
) -> tuple[list[Path], list[float]]:
    """``zoo sample`` of a world model checkpoint's task (module docstring)."""
    horizon = _checked_horizon(task, horizon)
    if (val_index is None) == (lerobot is None):
        raise UsageError("give --val-index N, or --lerobot DIR with --episode E")
    if lerobot is not None:
        if episode is None:
            raise UsageError("--lerobot needs --episode E (an episode_index of the dataset)")
        source = lerobot_rollout(task, lerobot, episode, start, horizon, camera, action)
    else:
        source = val_rollout(task, int(val_index), horizon)
    task.eval()
    return rollout_to_files(task, source, horizon, out, zero_actions, guidance, steps)


@SAMPLERS.register("world_model")
class RolloutSampler(Sampler):
    """``zoo sample`` of a world model checkpoint: an autoregressive rollout of val rollout
    ``--val-index`` or of an episode of a local LeRobot dataset (``--lerobot``), as frames and a
    GIF beside the truth, with its PSNR per step."""

    summary = "a rollout of a val episode or of a local LeRobot episode"
    tiny_arguments = ("--val-index", "0", "--horizon", "2")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        source = parser.add_mutually_exclusive_group()
        source.add_argument("--val-index", type=int, help="roll out this val rollout")
        source.add_argument(
            "--lerobot", type=Path, help="a local LeRobot dataset to roll out an episode of"
        )
        parser.add_argument("--episode", type=int, help="--lerobot: the episode_index")
        parser.add_argument("--start", type=int, default=0, help="--lerobot: the first step")
        parser.add_argument(
            "--camera", help="--lerobot: camera key (default: the model's data node's)"
        )
        parser.add_argument(
            "--action", help="--lerobot: action key (default: the model's data node's)"
        )
        parser.add_argument(
            "--horizon", type=int, help="frames to roll out (default: the task's horizon)"
        )
        parser.add_argument(
            "--zero-actions",
            action="store_true",
            help="zero the actions (does the model follow them?)",
        )
        parser.add_argument("--guidance", type=float, help="guidance scale (default: the model's)")
        parser.add_argument("--steps", type=int, help="sampler steps (default: the model's)")

    def sample(self, task: WorldModelTask, args: argparse.Namespace) -> list[Path]:
        paths, psnr = sample_rollout(
            task, args.val_index, args.lerobot, args.episode, args.start, args.horizon,
            args.out, args.zero_actions, args.guidance, args.steps, args.camera, args.action,
        )  # fmt: skip
        if psnr:
            print("PSNR per step (dB): " + " ".join(f"{p:.2f}" for p in psnr))
        return paths
