"""What the robot video datamodules share: episodes of frames and actions held per split, the
training windows of K past frames, and the evaluation rollouts.

An episode of ``n`` steps has ``n`` frames and ``n`` actions, action ``t`` taken at frame ``t``
(the LeRobot convention: one row a step). A split stores its episodes one after the other,
``frames (N, C, H, W)`` uint8 and ``actions (N, A)`` float32, with ``offsets (E + 1,)``: episode
``e`` is rows ``offsets[e]:offsets[e + 1]``.

- A **window** (training, validation loss) is ``context (K, C, H, W)`` float in [0, 1], frames
  ``s .. s + K - 1`` of an episode, with ``actions (K, A)`` of the same steps and ``target (C, H,
  W)``, frame ``s + K``: every ``s`` from 0 to ``n - K - 1`` of every episode.
- A **rollout** (evaluation) starts from the same kind of context and runs ``H`` frames:
  ``future (H, C, H, W)`` frames ``s + K .. s + K + H - 1``, ``actions (K + H - 1, A)`` of steps
  ``s .. s + K + H - 2`` (prediction ``h`` reads ``actions[h : h + K]``), and
  ``other_actions``, the same of another rollout of the split (the shuffled-actions check).
  Rollouts start every ``H`` frames; the first ones of every episode come first, so that the
  first ``n`` rollouts spread over the episodes.

Actions are as stored (raw units); the task standardises them with the training split's
statistics (:meth:`VideoDataModule.action_statistics`).

A stage of a cascade trains on windows whose last ``m`` context frames were predicted by the
stage before it (:meth:`VideoDataModule.predict_context`): the previous stage rolls ``m`` frames
forward from the ground-truth window ``m`` steps earlier, feeding back its own predictions, and
those frames replace the window's last ``m``; the target stays the true next frame. Or, as a
rollout presents them, some windows show fewer of those frames (``shares`` of
:meth:`VideoDataModule.predict_context`, :func:`rollout_context_shares`). The
predictions live in the shared cache (``$ZOO_CACHE/predictions/<key>``), keyed by the previous
stage's checkpoint and the episodes. They are stored as uint8, like the frames: a context
differs from a live rollout's by the rounding, at most half a grey level.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from tqdm.auto import tqdm

from zoo.data.cache import BrokenCacheError, CacheFolder, CacheWriter
from zoo.data.derived import DerivedData
from zoo.data.samplers import ShardSampler
from zoo.data.split_data import PreparedDataModule
from zoo.errors import RecipeError, UsageError

log = logging.getLogger("zoo")


class EpisodeSplit:
    """One split's episodes in memory (module docstring).

    Args:
        frames: ``(N, C, H, W)`` uint8.
        actions: ``(N, A)`` float32.
        offsets: ``(E + 1,)`` row offsets of the episodes.
        episode_ids: ``(E,)`` each episode's id in its source (LeRobot's ``episode_index``).
    """

    def __init__(
        self,
        frames: np.ndarray,
        actions: np.ndarray,
        offsets: np.ndarray,
        episode_ids: np.ndarray | None = None,
    ) -> None:
        if len(frames) != len(actions) or offsets[-1] != len(frames) or offsets[0] != 0:
            raise ValueError(
                f"{len(frames)} frames, {len(actions)} actions and episode offsets ending at "
                f"{offsets[-1]} disagree"
            )
        self.frames = frames
        self.actions = actions
        self.offsets = np.asarray(offsets, dtype=np.int64)
        n = len(self.offsets) - 1
        self.episode_ids = np.arange(n) if episode_ids is None else np.asarray(episode_ids)

    @property
    def n_episodes(self) -> int:
        return len(self.offsets) - 1

    def __len__(self) -> int:
        """The number of episodes."""
        return self.n_episodes

    def length(self, episode: int) -> int:
        return int(self.offsets[episode + 1] - self.offsets[episode])

    def episode(self, episode: int) -> tuple[np.ndarray, np.ndarray]:
        """Frames ``(n, C, H, W)`` uint8 and actions ``(n, A)`` of ``episode``."""
        a, b = self.offsets[episode], self.offsets[episode + 1]
        return self.frames[a:b], self.actions[a:b]

    def starts(self, span: int, stride: int = 1) -> np.ndarray:
        """``(M, 2)`` (episode, first step) of every stretch of ``span`` steps, every ``stride``
        steps, ordered first step first (the first stretch of every episode comes first)."""
        pairs = [
            (e, s)
            for e in range(self.n_episodes)
            for s in range(0, self.length(e) - span + 1, stride)
        ]
        if not pairs:
            return np.zeros((0, 2), dtype=np.int64)
        pairs.sort(key=lambda p: (p[1], p[0]))
        return np.asarray(pairs, dtype=np.int64)


def frames_to_float(frames: np.ndarray) -> torch.Tensor:
    """uint8 frames ``(..., C, H, W)`` as float32 in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(frames)).float().div_(255.0)


class WindowDataset(Dataset):
    """Training windows of one split (module docstring); a key is an index or the
    ``(epoch, index)`` pair of the training sampler."""

    def __init__(self, split: EpisodeSplit, context: int) -> None:
        self.split = split
        self.context = context
        self.windows = split.starts(context + 1)

    def __len__(self) -> int:
        return len(self.windows)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        i = key[1] if isinstance(key, tuple) else key
        episode, start = self.windows[i]
        return self.window(int(episode), int(start), i)

    def window(self, episode: int, start: int, index: int) -> dict[str, torch.Tensor]:
        """The window of ``episode`` whose context starts at step ``start``, as item
        ``index``."""
        frames, actions = self.split.episode(episode)
        k = self.context
        return {
            "context": frames_to_float(frames[start : start + k]),
            "actions": torch.from_numpy(actions[start : start + k].astype(np.float32)),
            "target": frames_to_float(frames[start + k]),
            "index": torch.tensor(index),
        }


def rollout_context_shares(predicted: int, horizon: int) -> np.ndarray:
    """``(m + 1,)``: the share of a ``horizon``-step rollout's predictions whose context holds
    ``j = 0 .. m`` predicted frames, ``m = predicted``: step ``h`` (from 1) reads ``h - 1`` of
    its own predictions, counted up to ``m`` (a stage trained on a previous stage's ``m``
    predicted frames can show no more). A rollout of 10 steps and ``m = 2``: 0.1, 0.1, 0.8."""
    if predicted < 0 or horizon < 1:
        raise ValueError(f"predicted frames must be >= 0 and horizon >= 1: {predicted}, {horizon}")
    shown = np.minimum(np.arange(horizon), predicted)
    return np.bincount(shown, minlength=predicted + 1) / horizon


def predicted_counts(shares: np.ndarray, n: int) -> np.ndarray:
    """``(n,)`` how many predicted frames each of ``n`` windows shows, ``j`` on as close to
    ``shares[j] * n`` windows as whole windows allow (largest remainders), spread over the
    windows by a fixed permutation (the picks are in step order: neighbours differ)."""
    shares = np.asarray(shares, dtype=float)
    exact = shares / shares.sum() * n
    counts = np.floor(exact).astype(int)
    counts[np.argsort(counts - exact)[: n - counts.sum()]] += 1
    return np.random.default_rng(0).permutation(np.repeat(np.arange(len(shares)), counts))


class PredictedWindowDataset(WindowDataset):
    """The windows ``picks`` of a split with their last ``m`` context frames replaced by a
    previous stage's predictions (module docstring); ``index`` stays the pick's own.

    With ``shown`` a window shows fewer: ``j < m`` predicted frames, the context then ending
    ``m - j`` steps earlier (the same rollout of the previous stage, read ``j`` frames in), its
    target the true frame after it, so that one stage trains on the mix of true and predicted
    contexts a rollout presents (:func:`rollout_context_shares`).

    Args:
        split: the split's episodes.
        context: ``K``.
        picks: ``(M,)`` indices into the split's windows (:class:`WindowDataset`).
        predicted: ``(M, m, C, H, W)`` uint8, the predicted last ``m`` frames of each pick.
        shown: ``(M,)`` predicted frames each window shows, 0 to ``m`` (``None``: ``m``).
    """

    def __init__(
        self,
        split: EpisodeSplit,
        context: int,
        picks: np.ndarray,
        predicted: np.ndarray,
        shown: np.ndarray | None = None,
    ) -> None:
        super().__init__(split, context)
        if len(picks) != len(predicted) or (len(picks) and picks.max() >= len(self.windows)):
            raise ValueError(
                f"{len(picks)} picked windows of {len(self.windows)} and {len(predicted)} "
                "predictions disagree"
            )
        self.picks = np.asarray(picks, dtype=np.int64)
        self.predicted = predicted
        m = predicted.shape[1]
        self.shown = np.full(len(picks), m) if shown is None else np.asarray(shown)
        if (
            len(self.shown) != len(picks)
            or self.shown.min(initial=0) < 0
            or self.shown.max(initial=0) > m
        ):
            raise ValueError(f"shown must give 0 to {m} predicted frames for each of {len(picks)}")

    def __len__(self) -> int:
        return len(self.picks)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        j = key[1] if isinstance(key, tuple) else key
        pick = int(self.picks[j])
        episode, start = self.windows[pick]
        shown = int(self.shown[j])
        m = self.predicted.shape[1]
        item = self.window(int(episode), int(start) - (m - shown), pick)
        if shown:
            item["context"][-shown:] = frames_to_float(self.predicted[j, :shown])
        return item


#: a rollout function of :meth:`VideoDataModule.predict_context`: ``(context (B, K, C, H, W),
#: actions (B, K + m - 1, A), index (B,), split) -> (B, m, C, H, W)`` frames in [0, 1]
ContextRollout = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, str], torch.Tensor]
#: the layout of a predictions cache entry
PREDICTIONS_FORMAT = 1


class RolloutDataset(Dataset):
    """Evaluation rollouts of one split (module docstring)."""

    def __init__(self, split: EpisodeSplit, context: int, horizon: int) -> None:
        if horizon < 1:
            raise UsageError(f"the rollout horizon must be at least 1, got {horizon}")
        self.split = split
        self.context = context
        self.horizon = horizon
        self.rollouts = split.starts(context + horizon, stride=horizon)

    def __len__(self) -> int:
        return len(self.rollouts)

    def _actions(self, i: int) -> np.ndarray:
        episode, start = self.rollouts[i]
        _, actions = self.split.episode(int(episode))
        return actions[start : start + self.context + self.horizon - 1].astype(np.float32)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        episode, start = self.rollouts[i]
        frames, _ = self.split.episode(int(episode))
        k, h = self.context, self.horizon
        other = (i + max(1, len(self) // 2)) % len(self)
        return {
            "context": frames_to_float(frames[start : start + k]),
            "future": frames_to_float(frames[start + k : start + k + h]),
            "actions": torch.from_numpy(self._actions(i)),
            "other_actions": torch.from_numpy(self._actions(other)),
            "index": torch.tensor(i),
            "episode": torch.tensor(int(self.split.episode_ids[episode])),
            "start": torch.tensor(int(start)),
        }


class VideoDataModule(PreparedDataModule):
    """Base of the robot video datamodules: a subclass says where its cache entry lies
    (:attr:`cache`), how to fill it (``_write(writer, progress)``) and how to read it into
    :class:`EpisodeSplit` (``_split_of(split, arrays, count)``), and sets :attr:`action_dim`.

    Args:
        context_frames: ``K``, past frames a window holds.
        horizon: frames a rollout runs (an evaluation setting: the task sets it from its own
            ``horizon``).
        batch_size: windows per batch.
        num_workers: DataLoader worker processes.
        seed: seed of the training order.
    """

    item_word = "window"
    size_settings = "data.n_episodes, data.val_fraction, data.n_heldout, or a shorter horizon"

    def __init__(
        self, context_frames: int, horizon: int, batch_size: int, num_workers: int, seed: int
    ) -> None:
        super().__init__(batch_size, num_workers, seed)
        if context_frames < 1:
            raise RecipeError(f"data.context_frames must be at least 1, got {context_frames}")
        self.context_frames = context_frames
        self.horizon = horizon
        self.splits: dict[str, EpisodeSplit] = {}
        #: split -> (picked windows (M,), predicted last frames (M, m, C, H, W) uint8)
        self.predicted: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        #: the share of the picked windows showing 0 .. m predicted frames (``None``: all m)
        self.predicted_shares: np.ndarray | None = None

    #: values of an action (set by the subclass)
    action_dim: int = 0
    #: the frames' channels and side
    channels: int = 3
    frame_size: int = 64

    # -- preparation ------------------------------------------------------------------------------

    prepared_what = "episodes"
    stored_items = "episodes"

    @property
    def cache_dir(self) -> Path:
        return self.cache.folder

    # -- items ------------------------------------------------------------------------------------

    def dataset(self, split: str) -> WindowDataset:
        """The training windows of ``split``; those of a cascade's stage once
        :meth:`predict_context` ran."""
        if split in self.predicted:
            picks, frames = self.predicted[split]
            shares = self.predicted_shares
            shown = None if shares is None else predicted_counts(shares, len(picks))
            return PredictedWindowDataset(
                self._split(split), self.context_frames, picks, frames, shown
            )
        dataset = WindowDataset(self._split(split), self.context_frames)
        if len(dataset) == 0:
            raise RecipeError(
                f"the {split} split has no episode longer than data.context_frames + 1 = "
                f"{self.context_frames + 1} steps"
            )
        return dataset

    def predict_context(
        self,
        source: Path,
        frames: int,
        rollout: ContextRollout,
        windows: int,
        batch_size: int = 256,
        progress: bool = True,
        shares: np.ndarray | None = None,
    ) -> Path:
        """Make the training and validation windows a cascade's stage: their last ``frames``
        context frames predicted by ``rollout`` (the previous stage), read from the derived
        dataset's cache entry (:class:`zoo.data.derived.DerivedData`)
        ``predictions/<source key>-m<frames>-w<windows>-<episodes>`` (``episodes``: this
        datamodule's own entry) or computed into it. Returns the entry.

        Args:
            source: the previous stage's checkpoint: its hash (its recipe holds its data, model
                and sampler) and its file's digest name the predictions.
            frames: ``m``, at most ``K``; windows that start fewer than ``m`` steps into their
                episode have no ``m`` frames to roll from and are left out.
            rollout: the previous stage's rollout (:data:`ContextRollout`); item ``i``'s random
                numbers must come from ``(split, index[i])``, not from its batch.
            windows: training windows picked, evenly spread over the split's (all when it has
                fewer); val gets an eighth of them.
            batch_size: windows rolled at a time.
            shares: ``(frames + 1,)`` the share of windows that show ``0 .. frames`` of
                their predicted frames (:class:`PredictedWindowDataset`; ``None``: every
                window all of them). How the predictions are read, not what they are: the
                cache entry is the same.
        """
        if not 1 <= frames <= self.context_frames:
            raise RecipeError(
                f"a cascade's stage predicts 1 to data.context_frames = {self.context_frames} "
                f"context frames, not {frames}"
            )
        if windows < 1:
            raise RecipeError(f"task.cascade_windows must be at least 1, got {windows}")
        if shares is not None and len(shares) != frames + 1:
            raise ValueError(f"{len(shares)} shares for 0 to {frames} predicted frames")
        self.predicted_shares = None if shares is None else np.asarray(shares, dtype=float)
        self.setup()
        splits = [s for s in ("train", "val") if s in self.splits]
        derived = DerivedData(
            "predictions", source, {"m": frames, "w": windows}, "the previous stage's predictions"
        )

        def fill(writer: CacheWriter) -> None:
            counts = {}
            for split in splits:
                wanted = windows if split == "train" else max(1, windows // 8)
                picks, predicted = self._predict_split(
                    split, frames, rollout, wanted, batch_size, progress
                )
                writer.write_arrays(f"{split}.npz", {"picks": picks, "frames": predicted})
                counts[split] = len(picks)
            writer.meta = {"counts": counts, "frames": frames, "key": derived.source_key}

        def read(entry: CacheFolder) -> dict[str, tuple[np.ndarray, np.ndarray]]:
            meta = entry.read_meta()
            entry.verify(meta)
            out = {}
            for split, count in (meta.get("counts") or {}).items():
                arrays = entry.read_arrays(f"{split}.npz")
                picks, predicted = arrays.get("picks"), arrays.get("frames")
                if picks is None or predicted is None or len(picks) != count:
                    raise BrokenCacheError(entry.folder, f"{split}.npz does not hold {count}")
                out[split] = (picks, predicted)
            return out

        self.predicted = derived.load(PREDICTIONS_FORMAT, fill, read, self.cache.folder.name)
        return derived.entry(PREDICTIONS_FORMAT, self.cache.folder.name).folder

    def _predict_split(
        self,
        split: str,
        m: int,
        rollout: ContextRollout,
        wanted: int,
        batch_size: int,
        progress: bool,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The picked windows ``(M,)`` of ``split`` and their predicted last ``m`` frames."""
        episodes = self._split(split)
        base = WindowDataset(episodes, self.context_frames)
        usable = np.flatnonzero(base.windows[:, 1] >= m)
        if len(usable) == 0:
            raise RecipeError(
                f"no {split} window starts {m} steps into its episode: a cascade's stage needs "
                f"episodes of at least data.context_frames + {m + 1} steps"
            )
        picks = usable[np.unique(np.linspace(0, len(usable) - 1, wanted).round().astype(int))]
        k = self.context_frames
        shape = (len(picks), m, *episodes.frames.shape[1:])
        predicted = np.zeros(shape, dtype=np.uint8)
        chunks = range(0, len(picks), batch_size)
        for a in tqdm(chunks, desc=f"previous stage's predictions ({split})", disable=not progress):
            chunk = picks[a : a + batch_size]
            contexts, actions = [], []
            for w in chunk:
                episode, start = base.windows[w]
                ep_frames, ep_actions = episodes.episode(int(episode))
                first = int(start) - m
                contexts.append(ep_frames[first : first + k])
                actions.append(ep_actions[first : first + k + m - 1])
            out = rollout(
                frames_to_float(np.stack(contexts)),
                torch.from_numpy(np.stack(actions).astype(np.float32)),
                torch.from_numpy(chunk),
                split,
            )
            if tuple(out.shape) != (len(chunk), *shape[1:]):
                raise ValueError(
                    f"the previous stage's rollout gave {tuple(out.shape)}, expected "
                    f"{(len(chunk), *shape[1:])}"
                )
            predicted[a : a + len(chunk)] = (out.float().clamp(0, 1) * 255).round().byte().numpy()
        return picks, predicted

    def rollouts(self, split: str) -> RolloutDataset:
        """The rollouts of ``split`` over :attr:`horizon` frames."""
        return RolloutDataset(self._split(split), self.context_frames, self.horizon)

    def check_rollouts(self) -> None:
        """Refuse a horizon that no episode of an evaluated split is long enough for (before
        training, not after it).

        Raises:
            UsageError: naming the split and the steps a rollout needs.
        """
        for split in self.eval_splits:
            if len(self.rollouts(split)) == 0:
                longest = max(self._split(split).length(e) for e in range(len(self._split(split))))
                raise UsageError(
                    f"no {split} episode has data.context_frames + horizon = "
                    f"{self.context_frames + self.horizon} steps for a rollout (the longest has "
                    f"{longest}); use a shorter horizon (task.horizon)"
                )

    def val_dataloader(self) -> DataLoader:
        self._check_every_process_has_an_item(["val"], {"val": len(self.dataset("val"))})
        return self._eval_loader("val")

    def test_dataloader(self) -> list[DataLoader]:
        """The rollouts of val, then of the held-out split when there is one."""
        self.check_rollouts()
        datasets = {split: self.rollouts(split) for split in self.eval_splits}
        self._check_every_process_has_an_item(
            list(datasets), {s: len(d) for s, d in datasets.items()}
        )
        rank, world = self._process()
        return [
            DataLoader(d, sampler=ShardSampler(len(d), rank, world), **self._loader_options())
            for d in datasets.values()
        ]

    def action_statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation ``(A,)`` of the training split's actions (a constant
        value gets 1)."""
        actions = self._split("train").actions.astype(np.float64)
        std = actions.std(axis=0)
        return actions.mean(axis=0).astype(np.float32), np.where(std > 1e-6, std, 1.0).astype(
            np.float32
        )

    # -- pictures ---------------------------------------------------------------------------------

    def write_preview(self, path: Path, episodes: int = 2, frames: int = 8) -> Path:
        """A strip of every ``(n // frames)``-th frame of the first training episodes, one row an
        episode and camera (:func:`zoo.systems.world_model.video.write_strip`)."""
        from zoo.systems.world_model.video import write_strip

        split = self._split("train")
        rows, labels = [], []
        for e in range(min(episodes, split.n_episodes)):
            for camera, camera_frames in self.preview_cameras(split, e).items():
                every = max(1, len(camera_frames) // frames)
                rows.append(camera_frames[::every][:frames])
                labels.append(f"episode {int(split.episode_ids[e])}, {camera}")
        return write_strip(rows, labels, path)

    def preview_cameras(self, split: EpisodeSplit, episode: int) -> dict[str, np.ndarray]:
        """The frames ``(n, C, H, W)`` of ``episode`` from each camera the preview shows."""
        return {"camera": split.episode(episode)[0]}

    def describe(self) -> dict[str, Any]:
        """Counts of episodes and steps a split, for ``zoo prepare``."""
        self.setup()
        return {
            s: f"{v.n_episodes} episodes, {len(v.frames)} steps" for s, v in self.splits.items()
        }
