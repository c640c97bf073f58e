"""A small 3D CNN classifier of occupancy grids, ``task/voxel_classifier``: it scores the pre-grasp
paper's
class-conditional samples (does a sample of class *c* look like a *c*?)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric
from torchmetrics.classification import MulticlassAccuracy

from zoo.data.split_data import IN_DISTRIBUTION_SPLITS
from zoo.errors import RecipeError
from zoo.models.attention import _groups
from zoo.registry import TASKS
from zoo.systems.voxel_ldm.vae import VOXEL_DATA_MEMBERS, VOXEL_DATA_READS, check_voxel_data
from zoo.tasks.base import Task
from zoo.tasks.lr_schedule import LRSchedule


class VoxelCNN(nn.Module):
    """``(B, R, R, R)`` grids -> ``(B, n_classes)`` logits: per level a 3x3x3 convolution,
    GroupNorm, SiLU and max pooling, then global average pooling and a linear layer.

    Example:
        >>> VoxelCNN(n_classes=3, channels=(8, 16))(torch.rand(2, 16, 16, 16)).shape
        torch.Size([2, 3])
    """

    def __init__(self, n_classes: int, channels: Sequence[int] = (16, 32, 64)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = 1
        for c in channels:
            layers += [nn.Conv3d(width, c, 3, padding=1), nn.GroupNorm(_groups(c), c), nn.SiLU()]
            layers.append(nn.MaxPool3d(2))
            width = c
        self.features = nn.Sequential(*layers)
        self.head = nn.Linear(width, n_classes)

    def forward(self, grid: torch.Tensor) -> torch.Tensor:
        x = grid.to(self.head.weight.dtype)[:, None] * 2 - 1
        return self.head(self.features(x).mean(dim=(2, 3, 4)))


@TASKS.register("voxel_classifier")
class VoxelClassifierTask(Task):
    """Train :class:`VoxelCNN` on the training grids' classes (their families).

    Metrics: ``val/accuracy`` (the classifier's own, reported beside the scores it gives) and
    ``val/loss``; the held-out family has no class the classifier knows, so it is not scored.

    Args:
        n_classes: the number of classes (the data's families: 4 for the built-in ones).
        channels: channels per level of the CNN.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
    """

    datamodule_needs = VOXEL_DATA_MEMBERS
    datamodule_reads = VOXEL_DATA_READS

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = ("channels=[8,8]",)

    stage = "voxel_classifier"
    monitor = "val/accuracy"
    monitor_mode = "max"
    summary_keys = ("train/loss", "val/loss", "val/accuracy")
    higher_is_better = {"accuracy": True, "loss": False}

    def __init__(
        self,
        n_classes: int = 4,
        channels: Sequence[int] = (16, 32, 64),
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
    ) -> None:
        super().__init__()
        if n_classes < 2:
            raise RecipeError(f"task.n_classes must be >= 2, got {n_classes}")
        self.n_classes = n_classes
        self.net = VoxelCNN(n_classes, channels)
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.accuracy = MulticlassAccuracy(n_classes, average="micro")
        self.val_loss = MeanMetric()  # states reduced over processes, as the accuracy's

    def check_compatible(self, datamodule) -> None:
        check_voxel_data(datamodule, "voxel_classifier", getattr(datamodule, "resolution", 0))

    def on_fit_start(self) -> None:
        check_class_count(self.trainer.datamodule, self.n_classes)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss = F.cross_entropy(self.net(batch["grid"]), batch["family"].long())
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(batch["grid"]))
        return loss

    def _evaluate(self, batch: dict[str, torch.Tensor]) -> None:
        logits = self.net(batch["grid"])
        labels = batch["family"].long()
        self.accuracy.update(logits, labels)
        self.log("val/accuracy", self.accuracy, on_epoch=True, add_dataloader_idx=False)
        self.val_loss.update(F.cross_entropy(logits, labels), len(labels))
        self.log("val/loss", self.val_loss, on_epoch=True, add_dataloader_idx=False)

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._evaluate(batch)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        if self.trainer.datamodule.eval_splits[dataloader_idx] in IN_DISTRIBUTION_SPLITS:
            self._evaluate(batch)


def check_class_count(datamodule, n_classes: int) -> None:
    """Refuse data with more classes than the task was built for."""
    families = datamodule.families
    if len(families) > n_classes:
        raise RecipeError(
            f"the data has {len(families)} classes ({', '.join(families)}) but task.n_classes "
            f"is {n_classes}; set task.n_classes: {len(families)}"
        )
