"""What the vision-to-touch estimators share, whatever their model: tables of per-property R²,
MAE and FID on val and on the held-out material types, the training mean as the floor row, the
paper's robustness perturbations of the evaluation images, a picture of estimates, and ``zoo
sample``'s one call (:meth:`TactileEstimationTask.estimate`).

A subclass (``task/tactile_regression``, ``task/gasf_gan``) builds its model, trains it, and says
what its rows estimate (:meth:`~TactileEstimationTask.estimate`,
:meth:`~TactileEstimationTask.eval_estimates`).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from zoo.errors import RecipeError
from zoo.models.feature_extractors import FeatureExtractor
from zoo.models.item_random import ItemRandom
from zoo.models.tactile_codes import TactileCode
from zoo.systems.vision_to_touch.code_features import ENCODER_PREFIX, CodeFeatureTask
from zoo.systems.vision_to_touch.materials import PROPERTY_NAMES
from zoo.systems.vision_to_touch.perturbations import (
    ANGLE_DEVIATIONS,
    PERTURBATIONS,
    deviating_views,
    perturb_images,
)
from zoo.systems.vision_to_touch.property_rows import PropertyRowMetrics, higher_is_better
from zoo.systems.vision_to_touch.surface_data import MEMBERS as SURFACE_DATA_MEMBERS
from zoo.systems.vision_to_touch.surface_data import READS as SURFACE_DATA_READS
from zoo.systems.vision_to_touch.surface_data import check_code_locations, check_surface_data
from zoo.tasks.evaluation_table import EvaluationTableTask
from zoo.tasks.pictures import picture_count
from zoo.tasks.required_stages import RequiredStage

#: the floor row: every material given the training set's mean of each property
TRAIN_MEAN = "train_mean"


class TactileEstimationTask(EvaluationTableTask):
    """The shared part of the Vision2Touch paper's tasks (module docstring).

    Args:
        code: the tactile code of the FID's images and the pictures.
        fid_extractor: FID's feature network (``null``: no FID); one trained in its own stage
            is linked from it (``${requires.features.task.encoder}``) and loaded from there.
        perturbation: an evaluation setting
            (:data:`~zoo.systems.vision_to_touch.perturbations.PERTURBATIONS`).
        pictures: val materials pictured after the evaluation.
        batch_size: this stage's batch size (``null``: the data node's).
    """

    datamodule_needs = SURFACE_DATA_MEMBERS
    datamodule_reads = SURFACE_DATA_READS

    #: the registered name, for messages
    task_name = "tactile"
    #: the row of the task's own model
    row_name = "model"
    monitor = "val/mean_r2"
    monitor_mode = "max"

    def __init__(
        self,
        code: TactileCode,
        fid_extractor: FeatureExtractor | None = None,
        perturbation: str = "none",
        pictures: int | bool = 4,
        batch_size: int | None = None,
    ) -> None:
        super().__init__()
        if perturbation not in PERTURBATIONS:
            raise RecipeError(
                f"task.perturbation={perturbation!r}; the settings are {', '.join(PERTURBATIONS)}"
            )
        self.code = code
        self.fid_extractor = fid_extractor
        if fid_extractor is not None:
            fid_extractor.requires_grad_(False).eval()
        self.perturbation = perturbation
        self.pictures = picture_count(pictures, 4)
        self.batch_size = batch_size
        self.register_buffer("train_mean", torch.zeros(code.properties))
        self.higher_is_better = {**higher_is_better(PROPERTY_NAMES), "loss": False}

    # -- what a subclass says ---------------------------------------------------------------------

    def estimate(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(B, 3, S, S)`` images in [0, 1] -> the model's ``(B, P)`` properties and
        ``(B, 1, s, s)`` code images."""
        raise NotImplementedError(f"{type(self).__name__} must implement estimate(images)")

    def eval_estimates(
        self, images: torch.Tensor, split: str
    ) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        """Every row's ``(values, codes)`` of a batch of evaluation images: the model's and the
        training mean's (a subclass may add rows; :meth:`eval_rows` lists the same)."""
        mean = self.train_mean.expand(len(images), -1)
        return {
            self.row_name: self.estimate(images),
            TRAIN_MEAN: (mean, self.code.encode_uniform(mean)),
        }

    def eval_rows(self) -> list[str]:
        return [self.row_name, TRAIN_MEAN]

    # -- stages -----------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        check_surface_data(datamodule, self.task_name, self.code)

    def required_stages(self) -> list[RequiredStage]:
        """The stage that trained the FID feature extractor, when it is one (frozen)."""
        if self.fid_extractor is None or not self.fid_extractor.trained_in_stage:
            return []
        return [
            RequiredStage(
                "features", CodeFeatureTask, "weights", into="fid_extractor",
                prefix=ENCODER_PREFIX,
                missing="task.fid_extractor is trained in its own stage: add `requires: "
                "{features: gasf_features.yaml}` and link `fid_extractor: "
                "${requires.features.task.encoder}`, or set task.fid_extractor: null",
            )
        ]  # fmt: skip

    def on_fit_start(self) -> None:
        data = self.trainer.datamodule
        check_code_locations(self.code, data.locations, self.task_name)
        train = torch.as_tensor(data.targets("train"), dtype=torch.float32)
        self.train_mean.copy_(train.mean(0))

    # -- evaluation -------------------------------------------------------------------------------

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
        real_codes = self.code.encode(batch["properties"])
        for row, (values, codes) in self.eval_estimates(images, split).items():
            self.metric_row(split, row).update(values, batch["target"], codes, real_codes)

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """The first ``pictures`` materials of the first evaluated split (test), as evaluated
        (under :attr:`perturbation`): the image, the code images of the truth and of the
        estimate, and the properties."""
        from torch.utils.data import default_collate

        from zoo.systems.vision_to_touch.pictures import plot_property_estimates

        data = self.datamodule
        split = data.eval_splits[0]
        dataset = data.dataset(split)
        count = min(self.pictures, len(dataset))
        batch = {k: v.to(self.device) for k, v in default_collate(
            [dataset[i] for i in range(count)]).items()}  # fmt: skip
        images = self.eval_images(batch, split)
        estimate, codes = self.estimate(images)
        true_codes = self.code.encode(batch["properties"])
        items = [
            {
                "image": images[i].cpu().numpy(),
                "true": batch["target"][i].cpu().numpy(),
                "estimate": estimate[i].cpu().numpy(),
                "true_code": true_codes[i, 0].cpu().numpy(),
                "estimate_code": codes[i, 0].cpu().numpy(),
                "label": f"{split} {i}: {data.types[int(batch['type'][i])]}",
            }
            for i in range(count)
        ]
        suffix = "" if self.perturbation == "none" else f"_{self.perturbation}"
        path = plot_property_estimates(
            items,
            data.property_names,
            folder / f"property_estimates{suffix}.png",
            title=f"{self.row_name} estimates of val materials (perturbation: {self.perturbation})",
        )
        return {"property_estimates": [path]}
