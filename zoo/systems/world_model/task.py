"""The visual-prediction paper's action-conditioned frame prediction, ``task/world_model``: a thin
specialisation of the generic core (:mod:`zoo.tasks.latent_generative`) whose "latents" are frames.

The denoiser (``denoiser/unet`` with ``dims: 2``) generates the next frame of a robot camera
from its K past frames (stacked on the input channels) and the K actions (FiLM,
``h' = FC(a) * h + FC(t)`` with ``embedding: multiplicative``), under any objective (flow
matching in the recipes). Two targets (the paper's Section 3.3):

- ``frame``: the next frame itself, ``x1 = 2 f_{t+1} - 1``;
- ``difference``: the change from the last past frame, ``x1 = 2 (f_{t+1} - f_t)``; a sample
  is turned back into a frame by ``f_t + x / 2``, exactly as at training.

Either is standardised per channel with statistics of the training windows. The actions are
standardised with the training split's mean and deviation (saved in the checkpoint), so that
"zero actions" stay zero in the data's own units.

Evaluation rolls the model forward autoregressively over ``horizon`` frames (each prediction
fed back as the newest past frame) from the start of val and held-out rollouts
(:mod:`zoo.systems.world_model.video_episodes`), and compares with the true frames
(:mod:`zoo.systems.world_model.evaluation`). Rows:

====================  =============================================================
row                   rollout
====================  =============================================================
``flow_difference``   the model with the episode's actions (``<objective>_<target>``)
``zero_actions``      the same, the actions zeroed in the data's units (same noise):
                      ``moved`` says how far the prediction moves
``shuffled_actions``  the same, with another rollout's actions (a split of one
                      rollout has no other: its own)
``copy_last``         the last past frame repeated (the baseline to beat)
====================  =============================================================

The model's own row also has ``moved``: how far its rollout is from the zeroed-action one (the
same value as ``zero_actions``' own), so that a table of several models shows each one's action
sensitivity beside its PSNR.

Under ``<split>_difference/model_vs_<row>/psnr`` the table pairs the model's rollouts with each
other row's, rollout by rollout (each rollout's PSNR averaged over its steps), with a paired
bootstrap 95 % interval: whether the model beats copying the last frame, and whether it reads
the actions (an interval against ``zero_actions`` that holds 0 says it does not).

**Cascades** (the paper's Section 3.4; ``recipes/world_model_cascade.yaml``). Stage ``i`` of a
cascade (``cascade_stage: i``, from the recipe's ``cascade:`` section) requires stage ``i - 1``
as ``requires.previous``. Before it trains, stage ``i - 1`` rolls ``m = min(i - 1, K)`` frames
forward from a ground-truth window of the training (and validation) episodes, feeding back its
own predictions, and those frames become the last ``m`` of stage ``i``'s context, the rest
ground truth; the target is the next true frame, and the difference target is taken against the
last context frame, predicted, as in a rollout (up to the predictions' uint8 rounding;
:meth:`~zoo.systems.world_model.video_episodes.VideoDataModule.predict_context`, cached by the
previous stage's hash and checkpoint). The last stage is the one that samples. ``cascade_init:
previous`` starts each stage from the previous one's weights instead of a new network. A rollout's
first step reads an all-true context, its second one predicted frame, and so on:
``cascade_contexts: rollout`` trains a stage on that mix (0 to ``m`` of the previous stage's
frames, in the shares a rollout of ``horizon`` steps presents) instead of ``m`` predicted
frames in every window.

Zeroed actions are zeros in the data's own units: for joint velocities (the built-in data,
DROID's) the arm holding still, a plausible input; for actions that are absolute positions
they would be out of the training distribution, and ``moved`` would measure that instead.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch import nn

from zoo.checkpoint import load as load_checkpoint
from zoo.checkpoint import read_checkpoint
from zoo.errors import RecipeError, UsageError
from zoo.models.condition import Condition, Conditioner
from zoo.models.denoisers import Denoiser
from zoo.models.objectives import Objective
from zoo.registry import TASKS, Factory
from zoo.systems.world_model.evaluation import (
    HIGHER_IS_BETTER,
    RolloutMetrics,
    higher_is_better,
    reported_steps,
)
from zoo.systems.world_model.video_episodes import rollout_context_shares
from zoo.tasks.latent_generative import LatentGenerativeTask, Standardize
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.pictures import PICTURES_FOLDER, picture_count
from zoo.tasks.required_stages import RequiredStage

Target = Literal["frame", "difference"]
#: the rows whose actions were changed, and what they were changed to
ACTION_ROWS = ("zero_actions", "shuffled_actions")


@TASKS.register("world_model")
class WorldModelTask(LatentGenerativeTask):
    """Next-frame generation from past frames and actions (module docstring).

    Args:
        denoiser: the denoiser node (``unet``); the task supplies the frame's shape and the
            condition's widths.
        objective: ``flow_matching`` (the seed), ``ddpm`` or ``edm``.
        conditioner: the conditioner node (``actions``; the task supplies ``context_frames``,
            ``action_dim`` and ``channels``).
        target: ``frame`` or ``difference`` (module docstring).
        frame_size: side of the frames (link it: ``${data.frame_size}``).
        channels: channels of a frame.
        context_frames: ``K`` (link it: ``${data.context_frames}``).
        action_dim: values of an action (4 for ``datamodule/robot_video``; a LeRobot
            dataset's action width).
        standardize: the target's standardisation (``channel``, ``element``, ``none``).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        sample_steps: sampler steps a frame (the seed: 10).
        p_uncond: action dropout of classifier-free guidance (0: no guidance).
        guidance_scale: the guidance scale over actions at sampling (evaluation-only).
        horizon: frames a rollout runs at evaluation (an evaluation setting; with
            ``cascade_contexts: rollout`` it also sets a stage's training mix).
        eval_rollouts: rollouts of each split evaluated.
        statistics_windows: training windows the target's statistics are taken from.
        pictures: after the evaluation, the metrics' curves over the rollout's steps, and
            strips and GIFs of this many first rollouts of each split (0: none; the curves'
            table, ``rollout_steps.csv``, is written either way).
        batch_size: this stage's batch size (``null``: the data node's).
        report_steps: the rollout steps whose PSNR and SSIM the table reports besides their
            means (``psnr_5``, ...; the last step always), those beyond ``horizon`` dropped.
        cascade_stage: ``i``, this model's place in a cascade (module docstring; link it:
            ``${cascade.stage}``); 1 trains on ground-truth windows only.
        cascade_windows: training windows a stage ``i > 1`` trains on (their context partly
            predicted by stage ``i - 1``, which costs ``m`` sampled frames each); val gets an
            eighth as many.
        pretrained_stage: a required stage (``task/frame_denoiser``) whose denoiser's encoder
            starts this one's before training (``denoiser/resnet_unet``; ``null``: none).
        cascade_init: where a stage ``i > 1`` starts: ``scratch`` (the paper's cascade, a new
            network) or ``previous`` (stage ``i - 1``'s weights, fine-tuned on its predictions).
        cascade_contexts: the contexts a stage ``i > 1`` trains on: ``predicted`` (every
            window's last ``m`` frames predicted by stage ``i - 1``) or ``rollout`` (0 to ``m``
            of them, in the shares a rollout of ``horizon`` steps presents, its first step's
            context all true: ``video_episodes.rollout_context_shares``). The mix is the
            sampling stage's: a stage is the same run whether it samples (the last of a chain)
            or feeds the next one (rolled ``i`` steps, 0 to ``i - 1`` predicted frames evenly),
            since ``cascade.stages`` is in no hash.
    """

    datamodule_needs = ("rollouts", "check_rollouts", "action_statistics", "dataset", "eval_splits")
    datamodule_reads = "robot video (datamodule/robot_video or datamodule/lerobot)"

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "denoiser.channels=8",
        "conditioner.hidden=16",
        "sample_steps=2",
        "horizon=3",
        "eval_rollouts=2",
        "statistics_windows=16",
    )

    stage = "world_model"
    monitor = "val/loss"
    higher_is_better = HIGHER_IS_BETTER

    def __init__(
        self,
        denoiser: Factory[Denoiser],
        objective: Objective,
        conditioner: Factory[Conditioner],
        target: Target = "difference",
        frame_size: int = 64,
        channels: int = 3,
        context_frames: int = 5,
        action_dim: int = 4,
        standardize: Standardize = "channel",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        sample_steps: int = 10,
        p_uncond: float = 0.1,
        guidance_scale: float = 1.0,
        horizon: int = 10,
        eval_rollouts: int = 32,
        statistics_windows: int = 1024,
        pictures: int | bool = 3,
        batch_size: int | None = None,
        report_steps: Sequence[int] = (1, 5, 10),
        cascade_stage: int = 1,
        cascade_windows: int = 2048,
        pretrained_stage: str | None = None,
        cascade_init: Literal["scratch", "previous"] = "scratch",
        cascade_contexts: Literal["predicted", "rollout"] = "predicted",
    ) -> None:
        if target not in ("frame", "difference"):
            raise RecipeError(f"task.target must be 'frame' or 'difference', got {target!r}")
        if horizon < 1:
            raise UsageError(f"task.horizon must be at least 1, got {horizon}")
        if eval_rollouts < 1 or statistics_windows < 2:
            raise RecipeError("task.eval_rollouts must be >= 1 and statistics_windows >= 2")
        if cascade_stage < 1 or cascade_windows < 1:
            raise RecipeError(
                f"task.cascade_stage and task.cascade_windows must be at least 1, got "
                f"{cascade_stage} and {cascade_windows}"
            )
        if cascade_init not in ("scratch", "previous"):
            raise RecipeError(
                f"task.cascade_init must be 'scratch' or 'previous', got {cascade_init!r}"
            )
        if any(step < 1 for step in report_steps):
            raise RecipeError(f"task.report_steps count from 1, got {list(report_steps)}")
        super().__init__(
            latent_shape=(channels, frame_size, frame_size),
            denoiser=denoiser,
            objective=objective,
            conditioner=conditioner,
            conditioner_args={
                "context_frames": context_frames,
                "action_dim": action_dim,
                "channels": channels,
            },
            standardize=standardize,
            lr=lr,
            weight_decay=weight_decay,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            sample_steps=sample_steps,
            batch_size=batch_size,
            p_uncond=p_uncond,
            guidance_scale=guidance_scale,
        )
        if tuple(getattr(self.conditioner, "batch_keys", ())) != ("context", "actions"):
            raise RecipeError(
                "task/world_model reads past frames and actions: give it conditioner: "
                "{name: actions}"
            )
        self.target = target
        self.frame_size = frame_size
        self.channels = channels
        self.context_frames = context_frames
        self.action_dim = action_dim
        self.horizon = horizon
        self.eval_rollouts = eval_rollouts
        self.statistics_windows = statistics_windows
        self.pictures = picture_count(pictures, 3)
        #: each split's rows' metrics per rollout step, from the last evaluation
        self._steps: dict[str, dict[str, dict[str, list[float]]]] = {}
        self.report_steps = reported_steps(report_steps, horizon)
        self.higher_is_better = higher_is_better(self.report_steps)
        self.cascade_stage = cascade_stage
        self.cascade_windows = cascade_windows
        self.pretrained_stage = pretrained_stage
        self.cascade_init = cascade_init
        self.cascade_contexts = cascade_contexts
        if pretrained_stage and not hasattr(self.denoiser, "load_encoder"):
            raise RecipeError(
                f"task.pretrained_stage starts the denoiser's encoder from {pretrained_stage!r}, "
                f"but denoiser/{type(self.denoiser).__name__} has no pretrained encoder: use "
                "denoiser: {name: resnet_unet}"
            )
        self.register_buffer("action_mean", torch.zeros(action_dim))
        self.register_buffer("action_std", torch.ones(action_dim))

    # -- data -------------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        """The robot video must have this task's sizes."""
        wanted = {
            "context_frames": datamodule.context_frames,
            "action_dim": datamodule.action_dim,
            "frame_size": datamodule.frame_size,
            "channels": datamodule.channels,
        }
        for name, value in wanted.items():
            if getattr(self, name) != value:
                raise RecipeError(
                    f"task.{name} is {getattr(self, name)} but the data has {value}: set "
                    f"task.{name}={value} (or link it to the data node)"
                )

    # -- cascades ---------------------------------------------------------------------------------

    @property
    def predicted_frames(self) -> int:
        """``m = min(i - 1, K)``: the context frames of a training window that the previous
        stage of the cascade predicted (0 for a first stage)."""
        return min(self.cascade_stage - 1, self.context_frames)

    def required_stages(self) -> list[RequiredStage]:
        """The cascade's previous stage (``previous``: its predictions are this stage's
        contexts, and with ``cascade_init: previous`` its weights this stage's start), the frame
        denoiser whose encoder starts this one's (:attr:`pretrained_stage`), then the compared
        stages."""
        from zoo.systems.world_model.frame_denoiser import FrameDenoiserTask

        rows = []
        if self.cascade_stage > 1:
            rows.append(
                RequiredStage(
                    "previous", WorldModelTask, "checkpoint",
                    missing=f"task.cascade_stage is {self.cascade_stage}: the stage trains on "
                    "the predictions of the one before it, `requires: {previous: <stage "
                    "recipe>}`; write the recipe as a cascade (`cascade: {stages: N}`, "
                    "recipes/world_model_cascade.yaml)",
                )
            )  # fmt: skip
        if self.pretrained_stage:
            rows.append(
                RequiredStage(
                    self.pretrained_stage, FrameDenoiserTask, "weights", into="denoiser",
                    prefix="denoiser.encoder.", loader="load_encoder", frozen=False,
                    missing=f"task.pretrained_stage names it; add `requires: "
                    f"{{{self.pretrained_stage}: world_model_encoder.yaml}}`",
                )
            )  # fmt: skip
        if self.cascade_stage > 1 and self.cascade_init == "previous":
            rows.append(RequiredStage("previous", WorldModelTask, "weights", frozen=False))
        return [*rows, *super().required_stages()]

    def check_requirements(self, stages: set[str]) -> None:
        super().check_requirements(stages)
        check_weight_file(self.denoiser)

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        """Start the denoiser's encoder from its weight file, then take the required stages
        (:meth:`required_stages`), before training."""
        load_weight_file(self.denoiser)
        super().use_requirements(checkpoints)

    def previous_stage(self) -> WorldModelTask:
        """The cascade's previous stage, loaded from its checkpoint."""
        return load_checkpoint(self.required_checkpoints["previous"])

    def predict_context(self) -> None:
        """Give the datamodule's training and validation windows the previous stage's
        predictions as their last :attr:`predicted_frames` context frames (cached by its
        checkpoint; the previous stage is loaded only when they are not cached)."""
        m = self.predicted_frames
        loaded: list[WorldModelTask] = []

        def rollout(
            context: torch.Tensor, actions: torch.Tensor, index: torch.Tensor, split: str
        ) -> torch.Tensor:
            if not loaded:
                loaded.append(self.previous_stage().to(self.device))
            previous, device = loaded[0], self.device
            frames = previous.rollout(
                context.to(device), actions.to(device), index.to(device), split, horizon=m
            )
            return frames.cpu()

        shares = (
            rollout_context_shares(m, self.horizon) if self.cascade_contexts == "rollout" else None
        )
        self.datamodule.predict_context(
            self.check_previous(), m, rollout, self.cascade_windows, shares=shares
        )

    def check_previous(self) -> Path:
        """The previous stage's checkpoint, after checking that it is stage ``i - 1`` of the
        same data.

        Raises:
            RecipeError: the checkpoint is another stage, of other data, or has no hash.
        """
        from zoo.recipe import Recipe, data_hash

        path = Path(self.required_checkpoints["previous"])
        saved = read_checkpoint(path).get("zoo", {})
        if not saved.get("hash") or not saved.get("recipe"):
            raise RecipeError(f"{path} carries no recipe and hash: refit the previous stage")
        theirs = Recipe.from_yaml(saved["recipe"]).cfg
        stage = int(theirs.get("task", {}).get("cascade_stage", 1))
        if stage != self.cascade_stage - 1:
            raise RecipeError(
                f"requires.previous is stage {stage} of a cascade; stage {self.cascade_stage} "
                f"trains on stage {self.cascade_stage - 1}'s predictions"
            )
        if self.recipe_yaml:
            mine = Recipe.from_yaml(self.recipe_yaml).cfg
            if data_hash(mine["data"]) != data_hash(theirs["data"]):
                raise RecipeError(
                    "a cascade's stages share their data: requires.previous was trained on "
                    "another data node than this stage's"
                )
        return path

    # -- training ---------------------------------------------------------------------------------

    def on_fit_start(self) -> None:
        """Check that the evaluation's rollouts fit the episodes (before training, not after),
        give a cascade's stage its predicted contexts, then take the actions' and the
        target's statistics from the training split."""
        self.datamodule.horizon = self.horizon
        self.datamodule.check_rollouts()
        if self.cascade_stage > 1:
            self.predict_context()
        mean, std = self.datamodule.action_statistics()
        self.action_mean.copy_(torch.from_numpy(mean))
        self.action_std.copy_(torch.from_numpy(std))
        if self.standardize == "none":
            return
        dataset = self.datamodule.dataset("train")
        picks = np.unique(np.linspace(0, len(dataset) - 1, self.statistics_windows).astype(int))
        targets = []
        for chunk in np.array_split(picks, max(1, len(picks) // 256)):
            items = [dataset[int(i)] for i in chunk]
            context = torch.stack([it["context"] for it in items])
            target = torch.stack([it["target"] for it in items])
            targets.append(self.target_of(target, context[:, -1]))
        x = torch.cat(targets)
        axes = (0,) if self.standardize == "element" else (0, 2, 3)
        self.latent_mean.copy_(x.mean(axes).view_as(self.latent_mean))
        self.latent_std.copy_(x.std(axes).clamp(min=1e-4).view_as(self.latent_std))

    def encode_split(self, split: str) -> torch.Tensor:
        raise NotImplementedError(
            "task/world_model makes each batch's targets from its frames (target_latents)"
        )

    # -- targets and frames -----------------------------------------------------------------------

    def target_of(self, next_frame: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """The model's target ``(B, C, H, W)`` of the next frames given the last past ones
        (both in [0, 1]): ``2 f - 1`` or ``2 (f - last)``."""
        if self.target == "frame":
            return 2 * next_frame - 1
        return 2 * (next_frame - last)

    def frame_of(self, x: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """The inverse of :meth:`target_of`: frames in [0, 1] (clamped) of targets ``x``."""
        frame = (x + 1) / 2 if self.target == "frame" else last + x / 2
        return frame.clamp(0, 1)

    def target_latents(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        return self.target_of(batch["target"], batch["context"][:, -1])

    def condition(self, batch: dict[str, torch.Tensor]) -> Condition | None:
        """The conditioner's output on the batch, its actions standardised first."""
        actions = (batch["actions"] - self.action_mean) / self.action_std
        return self.conditioner({"context": batch["context"], "actions": actions})

    # -- prediction -------------------------------------------------------------------------------

    @torch.no_grad()
    def predict(
        self,
        context: torch.Tensor,
        actions: torch.Tensor,
        index: torch.Tensor,
        split: str,
        draw: int = 0,
        guidance: float | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        """The next frames ``(B, C, H, W)`` in [0, 1] after ``context (B, K, C, H, W)`` and
        ``actions (B, K, A)`` (raw units); item ``i``'s noise from ``(seed, split, "sample",
        index[i], draw)``."""
        batch = {"context": context, "actions": actions, "index": index}
        x = self.generate(batch, steps=steps, split=split, draw=draw, guidance=guidance)
        return self.frame_of(x, context[:, -1])

    @torch.no_grad()
    def rollout(
        self,
        context: torch.Tensor,
        actions: torch.Tensor,
        index: torch.Tensor,
        split: str,
        horizon: int | None = None,
        guidance: float | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        """An autoregressive rollout ``(B, H, C, H', W')``: prediction ``h`` reads the newest
        ``K`` frames (past ones, then its own predictions) and ``actions[:, h : h + K]``.

        Args:
            context: the first ``K`` frames ``(B, K, C, H', W')`` in [0, 1].
            actions: ``(B, K + H - 1, A)`` in the data's units.
            index: ``(B,)`` the items' keys for their noise (step ``h`` draws ``h + 1``).
            split: the split the keys belong to.
            horizon: ``H`` (``None``: from the actions' length).
        """
        k = self.context_frames
        horizon = actions.shape[1] - k + 1 if horizon is None else horizon
        if horizon < 1:
            raise UsageError(f"the rollout horizon must be at least 1, got {horizon}")
        if actions.shape[1] < k + horizon - 1:
            raise ValueError(
                f"a rollout of {horizon} frames reads {k + horizon - 1} actions; got "
                f"{actions.shape[1]}"
            )
        frames = context
        predictions = []
        for h in range(horizon):
            frame = self.predict(
                frames[:, -k:], actions[:, h : h + k], index, split, h + 1, guidance, steps
            )
            predictions.append(frame)
            frames = torch.cat([frames[:, 1:], frame[:, None]], dim=1)
        return torch.stack(predictions, dim=1)

    # -- evaluation -------------------------------------------------------------------------------

    @property
    def row_name(self) -> str:
        """``<objective>_<target>``: ``flow_difference``, ``flow_frame``, ..."""
        return f"{self.objective.row_label}_{self.target}"

    def eval_rows(self) -> list[str]:
        return [self.row_name, *ACTION_ROWS, "copy_last"]

    def variant_rows(self) -> list[str]:
        """The model's rollouts with zeroed and with shuffled actions."""
        return list(ACTION_ROWS)

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        moved = row in ACTION_ROWS or row == self.row_name
        return RolloutMetrics(self.horizon, moved=moved, report_steps=self.report_steps)

    def setup(self, stage: str) -> None:
        datamodule = self.trainer.datamodule if self._trainer is not None else None
        if stage == "test" and datamodule is not None:
            datamodule.horizon = self.horizon  # the rollouts' length is an evaluation setting
        super().setup(stage)

    def item_rollouts(
        self, batch: Mapping[str, torch.Tensor], split: str
    ) -> dict[str, torch.Tensor]:
        """Every row's rollout ``(B, H, C, H', W')`` of a batch of rollout items."""
        context, actions, index = batch["context"], batch["actions"], batch["index"]
        rollouts = {self.row_name: self.rollout(context, actions, index, split, self.horizon)}
        rollouts["zero_actions"] = self.rollout(
            context, torch.zeros_like(actions), index, split, self.horizon
        )
        rollouts["shuffled_actions"] = self.rollout(
            context, batch["other_actions"], index, split, self.horizon
        )
        rollouts["copy_last"] = context[:, -1:].expand(-1, self.horizon, -1, -1, -1)
        return rollouts

    @torch.no_grad()
    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        keep = batch["index"] < self.eval_rollouts
        if not bool(keep.any()):
            return
        batch = {k: v[keep] for k, v in batch.items()}
        future = batch["future"][:, : self.horizon]
        rollouts = self.item_rollouts(batch, split)
        model = rollouts[self.row_name]
        references = {self.row_name: rollouts["zero_actions"]}
        for row, frames in rollouts.items():
            reference = model if row in ACTION_ROWS else references.get(row)
            self.metric_row(split, row).update(frames, future, reference, batch["index"])

    def on_test_epoch_end(self) -> None:
        steps = {
            split: {row: metrics.per_step() for row, metrics in split_rows.items()}
            for split, split_rows in self.rows.items()
        }
        super().on_test_epoch_end()
        for split, rows in self.rows.items():
            with rows[self.row_name].items.sync_context():  # every process's rollouts
                mine = rows[self.row_name].items.per_item().cpu().numpy()
            for versus in (*ACTION_ROWS, "copy_last"):
                with rows[versus].items.sync_context():
                    theirs = rows[versus].items.per_item().cpu().numpy()
                self.log_paired_difference(split, versus, "psnr", mine, theirs)
        self._steps = steps
        root = self.trainer.default_root_dir if self._trainer is not None else None
        if root and self.trainer.is_global_zero:
            write_step_table(steps, Path(root) / PICTURES_FOLDER / "rollout_steps.csv")

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """The metrics' curves over the rollout's steps, and a strip (true frames above the
        model's and the zero-action rollout) and a GIF of the first :attr:`pictures` rollouts
        of every evaluated split."""
        from zoo.systems.world_model.video import plot_rollout_steps, write_rollout

        curves = plot_rollout_steps(self._steps, folder / "rollout_steps.png")
        per_split = self.pictures

        paths = []
        for split in self.datamodule.eval_splits:
            dataset = self.datamodule.rollouts(split)
            for i in range(min(per_split, len(dataset), self.eval_rollouts)):
                item = {k: v[None].to(self.device) for k, v in dataset[i].items()}
                rollouts = self.item_rollouts(item, split)
                paths += write_rollout(
                    item["context"][0, -1],
                    item["future"][0, : self.horizon],
                    {
                        self.row_name: rollouts[self.row_name][0],
                        "zero actions": rollouts["zero_actions"][0],
                    },
                    folder / f"rollout_{split}_{i}",
                    title=f"{split} episode {int(item['episode'])}, from step {int(item['start'])}",
                )
        return {"rollout_steps": [curves], "rollouts": paths}


def check_weight_file(denoiser: nn.Module) -> None:
    """The denoiser's pretrained weight file exists, if it names one (``resnet_unet``)."""
    check = getattr(denoiser, "check_weight_file", None)
    if check is not None:
        check()


def load_weight_file(denoiser: nn.Module) -> None:
    """Start the denoiser from its pretrained weight file, if it names one (``resnet_unet``):
    a fit's start only, so that a trained checkpoint never needs the file again."""
    load = getattr(denoiser, "load_weight_file", None)
    if load is not None:
        load()


def write_step_table(
    steps: Mapping[str, Mapping[str, Mapping[str, list[float]]]], path: Path
) -> Path:
    """The per-step PSNR and SSIM of every split and row as CSV: ``split,row,step,psnr,ssim``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["split", "row", "step", "psnr", "ssim"])
        for split, rows in steps.items():
            for row, values in rows.items():
                for h, (p, s) in enumerate(zip(values["psnr"], values["ssim"], strict=True)):
                    writer.writerow([split, row, h + 1, f"{p:.4f}", f"{s:.4f}"])
    return path
