"""``task/frame_denoiser``: a denoising autoencoder of single video frames, the stage that
pretrains a world model's encoder on the training frames where ImageNet weights cannot be had
(the visual-prediction paper's pretrained ResNet-34, measured here without them).

A frame ``f`` in [0, 1] is mapped to ``x = 2 f - 1``, noised with a level ``sigma`` drawn
uniformly from ``[0, max_sigma]`` per frame, ``x + sigma * eps``, and the denoiser (any 2D one;
``resnet_unet`` for the paper's option, with ``t = sigma / max_sigma``) predicts ``x``: mean
squared error. A world model names this stage in ``requires:`` and in its
``pretrained_stage``, and its own denoiser's encoder starts from this one's.

Evaluation: per split, the PSNR of the denoised frames and of the noisy input at
``sigma = eval_sigma`` (``<split>/denoised/psnr``, ``<split>/noisy/psnr``: the table ``zoo compare`` reads).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from zoo.errors import RecipeError
from zoo.models.denoisers import Denoiser
from zoo.models.item_random import GLOBAL, ItemRandom, Random
from zoo.registry import TASKS, Factory
from zoo.systems.world_model.evaluation import ImagePSNR
from zoo.systems.world_model.task import check_weight_file, load_weight_file
from zoo.tasks.base import Task
from zoo.tasks.lr_schedule import LRSchedule

ROWS = ("denoised", "noisy")


@TASKS.register("frame_denoiser")
class FrameDenoiserTask(Task):
    """Denoising autoencoder of the frames of robot video (module docstring).

    Args:
        denoiser: the denoiser node (``resnet_unet``); the task supplies ``shape``.
        frame_size: side of the frames (link it: ``${data.frame_size}``).
        channels: channels of a frame.
        max_sigma: the largest noise level of training, in units of ``2 f - 1``.
        eval_sigma: the noise level of the evaluation.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        batch_size: this stage's batch size (``null``: the data node's).
    """

    datamodule_needs = ("rollouts", "frame_size")
    datamodule_reads = "robot video frames (datamodule/robot_video or datamodule/lerobot)"

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = ("batch_size=4",)

    stage = "frame_denoiser"
    monitor = "val/loss"
    row_name = "denoised"
    higher_is_better = {"psnr": True}

    def __init__(
        self,
        denoiser: Factory[Denoiser],
        frame_size: int = 64,
        channels: int = 3,
        max_sigma: float = 1.0,
        eval_sigma: float = 0.5,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        batch_size: int | None = None,
    ) -> None:
        super().__init__()
        if not 0 < eval_sigma <= max_sigma:
            raise RecipeError(
                f"task.eval_sigma must lie in (0, max_sigma = {max_sigma}], got {eval_sigma}"
            )
        self.shape = (channels, frame_size, frame_size)
        self.denoiser = denoiser(shape=self.shape)
        self.max_sigma = max_sigma
        self.eval_sigma = eval_sigma
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.batch_size = batch_size
        self.rows = nn.ModuleDict()

    def check_compatible(self, datamodule: object) -> None:
        size = (datamodule.channels, datamodule.frame_size, datamodule.frame_size)
        if size != self.shape:
            raise RecipeError(
                f"task/frame_denoiser was built for frames {self.shape} but the data has {size}: "
                "link task.frame_size to ${data.frame_size}"
            )

    def check_requirements(self, stages: set[str]) -> None:
        check_weight_file(self.denoiser)

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        super().use_requirements(checkpoints)
        load_weight_file(self.denoiser)  # an ImageNet start, when the denoiser names a file

    def denoise(self, noisy: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
        """The clean ``x`` predicted from ``noisy (B, C, H, W)`` at levels ``sigma (B,)``."""
        return self.denoiser(noisy, sigma / self.max_sigma)

    def loss(
        self, frames: torch.Tensor, rng: Random = GLOBAL, sigma: float | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(loss, denoised, noisy)`` of frames ``(B, C, H, W)`` in [0, 1]; the levels drawn
        from ``rng`` unless ``sigma`` fixes them."""
        x = 2 * frames - 1
        n = len(x)
        if sigma is None:
            level = rng.rand((n,), self.device) * self.max_sigma
        else:
            level = torch.full((n,), sigma, device=self.device)
        noisy = x + level.view(-1, 1, 1, 1) * rng.randn(tuple(x.shape), self.device)
        denoised = self.denoise(noisy, level)
        return F.mse_loss(denoised, x), denoised, noisy

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss, _, _ = self.loss(batch["target"])
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(batch["target"]))
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        rng = ItemRandom.of(self.seed, "val", "loss", batch["index"])
        loss, _, _ = self.loss(batch["target"], rng)
        self.log("val/loss", loss, on_epoch=True, batch_size=len(batch["target"]))

    def setup(self, stage: str) -> None:
        datamodule = self.trainer.datamodule if self._trainer is not None else None
        if stage == "test" and datamodule is not None:
            datamodule.horizon = 1  # the evaluation reads one frame after each rollout's context

    def on_test_epoch_start(self) -> None:
        splits = self.trainer.datamodule.eval_splits
        self.rows = nn.ModuleDict(
            {s: nn.ModuleDict({r: ImagePSNR() for r in ROWS}) for s in splits}
        ).to(self.device)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.trainer.datamodule.eval_splits[dataloader_idx]
        frames = batch["future"][:, 0]  # the first frame after each rollout's context
        rng = ItemRandom.of(self.seed, split, "denoise", batch["index"])
        _, denoised, noisy = self.loss(frames, rng, self.eval_sigma)
        for row, x in (("denoised", denoised), ("noisy", noisy)):
            metric = self.rows[split][row]
            metric.update(((x + 1) / 2).clamp(0, 1), frames)
            self.log(
                f"{split}/{row}/psnr",
                metric,
                on_epoch=True,
                add_dataloader_idx=False,
                metric_attribute=f"rows.{split}.{row}",
            )
