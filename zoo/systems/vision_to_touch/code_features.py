"""FID's feature network for code images, trained in its own stage: ``task/code_features``.

A denoising autoencoder (:class:`~zoo.models.feature_extractors.CodeAutoencoder`) of the real
training code images (``task.code`` of the items' properties, with Gaussian noise of std
``noise`` added to the input); its encoder is the feature extractor that the tactile tasks'
FID reads (``fid_extractor: ${requires.features.task.encoder}``), loaded from this stage's
checkpoint and reused by hash.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric

from zoo.models.feature_extractors import CodeAutoencoder, CodeEncoder
from zoo.models.item_random import GLOBAL, ItemRandom, Random
from zoo.models.tactile_codes import TactileCode
from zoo.registry import TASKS
from zoo.systems.vision_to_touch.surface_data import MEMBERS as SURFACE_DATA_MEMBERS
from zoo.systems.vision_to_touch.surface_data import READS as SURFACE_DATA_READS
from zoo.systems.vision_to_touch.surface_data import check_code_locations, check_surface_data
from zoo.tasks.base import Task, log_eval_metric
from zoo.tasks.lr_schedule import LRSchedule

#: where this stage's checkpoint holds the encoder's weights
ENCODER_PREFIX = "autoencoder.encoder."


@TASKS.register("code_features")
class CodeFeatureTask(Task):
    """Train the code images' autoencoder; ``val/loss`` is its reconstruction MSE.

    Args:
        code: the tactile code of the images (``tactile_code/gasf``).
        encoder: the feature network (``feature_extractor/code_encoder``; ``in_channels`` 1).
        noise: std of the Gaussian noise on the input codes (a denoising autoencoder).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
    """

    datamodule_needs = SURFACE_DATA_MEMBERS
    datamodule_reads = SURFACE_DATA_READS

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "encoder.channels=[8,8]",
        "encoder.features=8",
    )

    stage = "features"

    def __init__(
        self,
        code: TactileCode,
        encoder: CodeEncoder,
        noise: float = 0.05,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
    ) -> None:
        super().__init__()
        self.code = code
        self.autoencoder = CodeAutoencoder(encoder, code.size)
        self.noise = noise
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.val_loss = MeanMetric()  # reduced over processes
        self.eval_metrics = nn.ModuleDict()

    def check_compatible(self, datamodule: object) -> None:
        check_surface_data(datamodule, "code_features", self.code)

    def on_fit_start(self) -> None:
        check_code_locations(self.code, self.trainer.datamodule.locations, "code_features")

    def loss(self, batch: dict[str, torch.Tensor], rng: Random = GLOBAL) -> torch.Tensor:
        codes = self.code.encode(batch["properties"])
        noisy = codes + self.noise * rng.randn(codes.shape, codes.device, codes.dtype)
        return F.mse_loss(self.autoencoder(noisy), codes)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss = self.loss(batch)
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(batch["index"]))
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        loss = self.loss(batch, ItemRandom.of(self.seed, "val", "loss", batch["index"]))
        self.val_loss.update(loss, len(batch["index"]))
        self.log("val/loss", self.val_loss, on_epoch=True)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        """``<split>/loss``: the reconstruction MSE of the split's codes, noise keyed by item."""
        split = self.trainer.datamodule.eval_splits[dataloader_idx]
        loss = self.loss(batch, ItemRandom.of(self.seed, split, "loss", batch["index"]))
        log_eval_metric(self, f"{split}/loss", MeanMetric, loss, len(batch["index"]))
