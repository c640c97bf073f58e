"""Seed 002's single-image baseline, ``task/tactile_regression``: a CNN from the surface image
straight to its 15 tactile properties, beside the per-property training mean.

The CNN (:class:`~zoo.models.property_cnn.PropertyCNN`) trains on the -45° images with the MSE
of the properties averaged over the locations (in units of the range, ÷ 100). The evaluation
table has two rows a split: ``cnn`` and ``train_mean`` (every material given the training set's
mean of each property: R² about 0, the floor a model must beat), each with per-property R² and
MAE, their means, and, with a feature extractor, the FID between the code images of the true
properties and of the estimates (an estimate is the same at every location).

Evaluation settings (``zoo eval CKPT task.perturbation=gaussian``): the seed's robustness
perturbations of :mod:`zoo.tasks.tactile.perturbations`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric
from torchmetrics.regression import R2Score

from zoo.errors import RecipeError
from zoo.geometry.surfaces import PROPERTY_NAMES
from zoo.models.feature_extractors import FeatureExtractor
from zoo.models.item_random import ItemRandom
from zoo.models.property_cnn import PropertyCNN
from zoo.models.tactile_codes import TactileCode
from zoo.registry import TASKS
from zoo.tasks.evaluation_table import EvaluationTableTask
from zoo.tasks.tactile.code_features import ENCODER_PREFIX
from zoo.tasks.tactile.perturbations import (
    ANGLE_DEVIATIONS,
    PERTURBATIONS,
    deviating_views,
    perturb_images,
)
from zoo.tasks.tactile.property_rows import PropertyRowMetrics, higher_is_better
from zoo.tasks.tactile.surface_data import check_code_locations, check_surface_data

ROWS = ("cnn", "train_mean")


@TASKS.register("tactile_regression")
class TactileRegressionTask(EvaluationTableTask):
    """Regress the 15 properties from one image (module docstring).

    Args:
        code: the tactile code of the FID's images and the pictures (link the feature
            stage's: ``${requires.features.task.code}``).
        channels: channels per level of the CNN.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        fid_extractor: FID's feature network (``null``: no FID). One trained in its own stage
            (``feature_extractor/code_encoder``) is linked from it,
            ``${requires.features.task.encoder}``, and its weights loaded from that stage.
        perturbation: an evaluation setting: what happens to the evaluation images
            (:data:`~zoo.tasks.tactile.perturbations.PERTURBATIONS`).
        pictures: val materials pictured after the evaluation (image, codes, properties).
        batch_size: this stage's batch size (``null``: the data node's).
    """

    stage = "tactile_regression"
    monitor = "val/mean_r2"
    monitor_mode = "max"
    summary_keys = ("train/loss", "val/loss", "val/mean_r2")
    frozen = ("fid_extractor",)
    row_name = "cnn"

    def __init__(
        self,
        code: TactileCode,
        channels: Sequence[int] = (32, 64, 128, 256),
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        fid_extractor: FeatureExtractor | None = None,
        perturbation: str = "none",
        pictures: int = 4,
        batch_size: int | None = None,
    ) -> None:
        super().__init__()
        if perturbation not in PERTURBATIONS:
            raise RecipeError(
                f"task.perturbation={perturbation!r}; the settings are {', '.join(PERTURBATIONS)}"
            )
        self.code = code
        self.net = PropertyCNN(code.properties, channels, value_range=code.value_range)
        self.fid_extractor = fid_extractor
        if fid_extractor is not None:
            fid_extractor.requires_grad_(False).eval()
        self.lr = lr
        self.weight_decay = weight_decay
        self.perturbation = perturbation
        self.pictures = pictures
        self.batch_size = batch_size
        self.register_buffer("train_mean", torch.zeros(code.properties))
        self.val_loss = MeanMetric()
        self.val_r2 = R2Score()  # the mean over properties of their R², over the val items
        self.higher_is_better = {**higher_is_better(PROPERTY_NAMES), "loss": False}

    # -- stages -----------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        check_surface_data(datamodule, "tactile_regression", self.code)

    def check_requirements(self, stages: set[str]) -> None:
        extractor = self.fid_extractor
        if extractor is not None and extractor.trained_in_stage and "features" not in stages:
            raise RecipeError(
                "task.fid_extractor is trained in its own stage: add `requires: {features: "
                "gasf_features.yaml}` and link `fid_extractor: ${requires.features.task.encoder}`"
                ", or set task.fid_extractor: null"
            )

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        from zoo.checkpoint import load_submodule

        super().use_requirements(checkpoints)
        if self.fid_extractor is not None and self.fid_extractor.trained_in_stage:
            load_submodule(self.fid_extractor, checkpoints["features"], ENCODER_PREFIX)

    def on_fit_start(self) -> None:
        data = self.trainer.datamodule
        check_code_locations(self.code, data.locations, "tactile_regression")
        train = torch.as_tensor(data.targets("train"), dtype=torch.float32)
        self.train_mean.copy_(train.mean(0))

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

    def configure_optimizers(self) -> torch.optim.Optimizer:
        params = [p for p in self.parameters() if p.requires_grad]
        return torch.optim.AdamW(params, lr=self.lr, weight_decay=self.weight_decay)

    # -- evaluation -------------------------------------------------------------------------------

    def eval_rows(self) -> list[str]:
        return list(ROWS)

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        return PropertyRowMetrics(self.datamodule.property_names, self.fid_extractor)

    def eval_images(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """The batch's images under :attr:`perturbation`, each item's random numbers from
        ``(seed, split, perturbation, index)``."""
        rng = ItemRandom.of(self.seed, split, self.perturbation, batch["index"])
        if self.perturbation in ANGLE_DEVIATIONS:
            data = self.datamodule
            view = data.view_angles[data.view]
            views = deviating_views(data.view_angles, view, self.perturbation, rng, len(rng))
            images = data.view_images(split, batch["index"].cpu().numpy(), views)
            return torch.from_numpy(images).to(batch["image"]).div(255)
        return perturb_images(batch["image"], self.perturbation, rng)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        images = self.eval_images(batch, split)
        estimates = {"cnn": self.net(images), "train_mean": self.train_mean.expand(len(images), -1)}
        real_codes = self.code.encode(batch["properties"])
        for row, estimate in estimates.items():
            codes = None
            if self.fid_extractor is not None:
                codes = self.code.encode_uniform(estimate)
            self.metric_row(split, row).update(estimate, batch["target"], codes, real_codes)

    def on_test_epoch_end(self) -> None:
        super().on_test_epoch_end()
        if self.pictures > 0 and self.trainer.default_root_dir and self.trainer.is_global_zero:
            self._write_pictures(Path(self.trainer.default_root_dir) / "pictures")

    @torch.no_grad()
    def _write_pictures(self, folder: Path) -> None:
        """The first ``pictures`` val materials, as evaluated (under :attr:`perturbation`): the
        image, the GASF codes of the truth and of the estimate, and the 15 properties."""
        from torch.utils.data import default_collate

        from zoo.viz.surfaces import plot_property_estimates

        data = self.datamodule
        dataset = data.dataset("val")
        count = min(self.pictures, len(dataset))
        batch = {k: v.to(self.device) for k, v in default_collate(
            [dataset[i] for i in range(count)]).items()}  # fmt: skip
        images = self.eval_images(batch, "val")
        estimate = self.net(images)
        true_codes = self.code.encode(batch["properties"])
        codes = self.code.encode_uniform(estimate)
        items = [
            {
                "image": images[i].cpu().numpy(),
                "true": batch["target"][i].cpu().numpy(),
                "estimate": estimate[i].cpu().numpy(),
                "true_code": true_codes[i, 0].cpu().numpy(),
                "estimate_code": codes[i, 0].cpu().numpy(),
                "label": f"val {i}: {data.types[int(batch['type'][i])]}",
            }
            for i in range(count)
        ]
        suffix = "" if self.perturbation == "none" else f"_{self.perturbation}"
        path = plot_property_estimates(
            items,
            data.property_names,
            folder / f"property_estimates{suffix}.png",
            title=f"CNN estimates of val materials (perturbation: {self.perturbation})",
        )
        log_image = getattr(self.logger, "log_image", None)
        if log_image is not None:
            log_image(key="property_estimates", images=[str(path)])
