"""The Vision2Touch paper's single-image baseline, ``task/tactile_regression``: a CNN from the
surface image straight to its 15 tactile properties, beside the per-property training mean.

The CNN (:class:`~zoo.models.property_cnn.PropertyCNN`) trains on the -45° images with the MSE
of the properties averaged over the locations (in units of the range, ÷ 100). The evaluation
table has two rows a split: ``cnn`` and ``train_mean`` (every material given the training set's
mean of each property: R² about 0, the floor a model must beat), each with per-property R² and
MAE, their means, and, with a feature extractor, the FID between the code images of the true
properties and of the estimates (an estimate is the same at every location).

Evaluation settings (``zoo eval CKPT task.perturbation=gaussian``): the paper's robustness
perturbations of :mod:`zoo.systems.vision_to_touch.perturbations`.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torchmetrics import MeanMetric
from torchmetrics.regression import R2Score

from zoo.models.feature_extractors import FeatureExtractor
from zoo.models.property_cnn import PropertyCNN
from zoo.models.tactile_codes import TactileCode
from zoo.registry import TASKS
from zoo.systems.vision_to_touch.estimation import TactileEstimationTask
from zoo.tasks.lr_schedule import LRSchedule


@TASKS.register("tactile_regression")
class TactileRegressionTask(TactileEstimationTask):
    """Regress the 15 properties from one image (module docstring).

    Args:
        code: the tactile code of the FID's images and the pictures (link the feature
            stage's: ``${requires.features.task.code}``).
        channels: channels per level of the CNN.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        fid_extractor: FID's feature network (``null``: no FID). One trained in its own stage
            (``feature_extractor/code_encoder``) is linked from it,
            ``${requires.features.task.encoder}``, and its weights loaded from that stage.
        perturbation: an evaluation setting: what happens to the evaluation images
            (:data:`~zoo.systems.vision_to_touch.perturbations.PERTURBATIONS`).
        pictures: val materials pictured after the evaluation (image, codes, properties).
        batch_size: this stage's batch size (``null``: the data node's).
    """

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = ("channels=[8,8]",)
    #: the setting that switches this task's pictures off
    pictures_off = "pictures=0"

    stage = "tactile_regression"
    task_name = "tactile_regression"
    summary_keys = ("train/loss", "val/loss", "val/mean_r2")
    frozen = ("fid_extractor",)
    row_name = "cnn"

    def __init__(
        self,
        code: TactileCode,
        channels: Sequence[int] = (32, 64, 128, 256),
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        fid_extractor: FeatureExtractor | None = None,
        perturbation: str = "none",
        pictures: int | bool = 4,
        batch_size: int | None = None,
    ) -> None:
        super().__init__(code, fid_extractor, perturbation, pictures, batch_size)
        self.net = PropertyCNN(code.properties, channels, value_range=code.value_range)
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.val_loss = MeanMetric()
        self.val_r2 = R2Score()  # the mean over properties of their R², over the val items

    def estimate(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The CNN's ``(B, P)`` properties and their code, the same at every location."""
        values = self.net(images)
        return values, self.code.encode_uniform(values)

    # -- training ---------------------------------------------------------------------------------

    def loss(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """``(loss, estimate (B, P))``: the MSE in units of the range."""
        estimate = self.net(batch["image"])
        scale = self.code.value_range
        return F.mse_loss(estimate / scale, batch["target"] / scale), estimate

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss, _ = self.loss(batch)
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(batch["image"]))
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        loss, estimate = self.loss(batch)
        self.val_loss.update(loss, len(estimate))
        self.val_r2.update(estimate, batch["target"])
        self.log("val/loss", self.val_loss, on_epoch=True)
        self.log("val/mean_r2", self.val_r2, on_epoch=True)
