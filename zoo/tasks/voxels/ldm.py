"""Seed 001's voxel latent diffusion, ``task/voxel_ldm``: a thin specialisation of the generic
core (:mod:`zoo.tasks.latent_generative`) over the frozen voxel VAE's ``(C, r, r, r)`` latents.

Evaluation (val, and the held-out family, which has no class to condition on, unconditionally):
PointFlow's MMD-CD, COV-CD and 1-NNA (:mod:`zoo.metrics.point_cloud_sets`) between the
generated and the real shapes' surface clouds (marching cubes of the grids), the classifier
stage's accuracy on the class-conditional samples, and the share of occupied voxels. Rows:

================  ===========================================================  =========
row               what is compared with the real shapes                        splits
================  ===========================================================  =========
``flow_class``    class-conditional samples at ``guidance_scale`` (the         val
                  objective's name first: ``ddpm_class``, ``edm_class``)
``uncond``        unconditional samples (guidance scale 0)                     both
``retrieval``     a random training shape of the asked class                   val
``vae_recon``     the VAE's reconstruction of the real shape (the ceiling)     both
================  ===========================================================  =========
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torchmetrics import MeanMetric

from zoo.errors import RecipeError, UsageError
from zoo.geometry.meshing import grid_surface_points
from zoo.metrics import PointFlowMetrics
from zoo.models.condition import Conditioner
from zoo.models.denoisers import Denoiser
from zoo.models.objectives import Objective
from zoo.models.voxel_vae import VoxelVAE
from zoo.registry import TASKS, Factory
from zoo.tasks.latent_generative import LatentGenerativeTask, Standardize
from zoo.tasks.voxels.classifier import check_class_count
from zoo.tasks.voxels.vae import check_voxel_data

HIGHER_IS_BETTER = {
    "mmd_cd": False,
    "cov_cd": True,
    "1nna_cd": None,  # 0.5 is best: below it the rows sit on their real shapes (vae_recon)
    "accuracy": True,
    "occupancy": None,
}


class VoxelRowMetrics(nn.Module):
    """One row of the voxel evaluation: PointFlow's set metrics of the row's clouds against the
    real ones, the share of occupied voxels, and (``scored``) the classifier's accuracy against
    the asked class."""

    def __init__(self, scored: bool) -> None:
        super().__init__()
        self.scored = scored
        self.clouds = PointFlowMetrics()
        self.occupancy = MeanMetric()
        self.accuracy = MeanMetric() if scored else None

    def update(
        self,
        clouds: torch.Tensor,
        real_clouds: torch.Tensor,
        grids: torch.Tensor,
        correct: torch.Tensor | None = None,
    ) -> None:
        """``clouds (B, N, 3)`` of the row, ``real_clouds (B, N, 3)``, the row's grids
        ``(B, R, R, R)`` bool and, for a scored row, ``correct (B,)`` bool."""
        self.clouds.update(clouds, real_clouds)
        self.occupancy.update(grids.flatten(1).float().mean(1))
        if self.accuracy is not None:
            self.accuracy.update(correct.float())

    def reset(self) -> None:
        for metric in (self.clouds, self.occupancy, self.accuracy):
            if metric is not None:
                metric.reset()

    def compute(self) -> dict[str, torch.Tensor]:
        out = dict(self.clouds.compute())
        out["occupancy"] = self.occupancy.compute()
        if self.accuracy is not None:
            out["accuracy"] = self.accuracy.compute()
        return out


@TASKS.register("voxel_ldm")
class VoxelLDMTask(LatentGenerativeTask):
    """Latent diffusion of occupancy grids through the frozen ``voxel_vae`` stage (seed 001).

    The latents are the VAE's posterior means of the grids, standardised per channel. With the
    ``class_label`` conditioner the model is class-conditional, and with ``p_uncond > 0`` it
    learns the unconditional model too (classifier-free guidance, :mod:`zoo.models.guidance`).

    Args:
        vae: the VAE node (link it: ``${requires.vae.task.vae}``); its weights come from the
            ``vae`` stage.
        denoiser: the denoiser node (``unet``); the task supplies the latent's shape and the
            condition's widths.
        objective: ``flow_matching``, ``ddpm`` or ``edm``.
        conditioner: ``class_label`` (the task supplies ``n_classes``), or ``null``.
        n_classes: the data's classes (its families: 4 for the built-in ones).
        standardize: the latents' standardisation (``channel``, ``element``, ``none``).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        sample_steps: sampler steps at evaluation.
        p_uncond: condition dropout of classifier-free guidance (0: no guidance; the recipe
            sets 0.1).
        guidance_scale: the guidance scale of the class-conditional samples (evaluation-only;
            the recipe sets 2).
        eval_shapes: shapes of each split evaluated (generated and real: the set metrics'
            100 and 100).
        eval_points: points sampled on each surface for the set metrics.
        classifier_stage: the required ``voxel_classifier`` stage that scores the samples
            (``null``: none).
        pictures: after the evaluation, picture samples of every class.
        batch_size: this stage's batch size (``null``: the data node's).
    """

    stage = "voxel_ldm"
    summary_keys = ("train/loss", "val/loss")
    higher_is_better = HIGHER_IS_BETTER
    frozen = ("vae",)

    def __init__(
        self,
        vae: VoxelVAE,
        denoiser: Factory[Denoiser],
        objective: Objective,
        conditioner: Factory[Conditioner] | None = None,
        n_classes: int = 4,
        standardize: Standardize = "channel",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        sample_steps: int = 50,
        p_uncond: float = 0.0,
        guidance_scale: float = 1.0,
        eval_shapes: int = 100,
        eval_points: int = 1024,
        classifier_stage: str | None = "classifier",
        pictures: bool = True,
        batch_size: int | None = None,
    ) -> None:
        if not isinstance(vae, VoxelVAE):
            raise RecipeError(f"task/voxel_ldm needs a vae/voxel, got {type(vae).__name__}")
        super().__init__(
            latent_shape=vae.latent_shape,
            denoiser=denoiser,
            objective=objective,
            conditioner=conditioner,
            conditioner_args={"n_classes": n_classes},
            standardize=standardize,
            lr=lr,
            weight_decay=weight_decay,
            sample_steps=sample_steps,
            batch_size=batch_size,
            p_uncond=p_uncond,
            guidance_scale=guidance_scale,
        )
        if eval_shapes < 2 or eval_points < 1:
            raise RecipeError("task.eval_shapes must be >= 2 and task.eval_points >= 1")
        self.vae = vae.requires_grad_(False).eval()
        self.n_classes = n_classes
        self.eval_shapes = eval_shapes
        self.eval_points = eval_points
        self.classifier_stage = classifier_stage
        self.pictures = pictures
        #: the classifier stage's task (not a submodule: its weights stay in its own run)
        self.scorers: dict[str, Any] = {}
        #: the class of each label (the data's families) and those seen in training, saved
        #: with the checkpoint
        self.class_names: list[str] = []
        self.trained_classes: list[str] = []
        self._train_by_class: dict[int, np.ndarray] | None = None

    # -- stages -----------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        check_voxel_data(datamodule, "voxel_ldm", self.vae.resolution)

    def check_requirements(self, stages: set[str]) -> None:
        if "vae" not in stages:
            raise RecipeError("task/voxel_ldm needs `requires: {vae: <voxel_vae recipe>}`")
        if self.classifier_stage and self.classifier_stage not in stages:
            raise RecipeError(
                f"task.classifier_stage is {self.classifier_stage!r} but requires: has no such "
                "stage; add `requires: {classifier: voxel_classifier.yaml}` or set "
                "task.classifier_stage: null"
            )
        super().check_requirements(stages)

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        from zoo.checkpoint import load_submodule

        load_submodule(self.vae, checkpoints["vae"], "vae.")
        super().use_requirements(checkpoints)

    def evaluation_requirements(self) -> list[str]:
        return [*super().evaluation_requirements(), *filter(None, [self.classifier_stage])]

    def use_evaluation_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        from zoo.checkpoint import load
        from zoo.tasks.voxels.classifier import VoxelClassifierTask

        super().use_evaluation_requirements(
            {s: p for s, p in checkpoints.items() if s != self.classifier_stage}
        )
        if self.classifier_stage:
            classifier = load(checkpoints[self.classifier_stage])
            if not isinstance(classifier, VoxelClassifierTask):
                raise RecipeError(
                    f"task.classifier_stage {self.classifier_stage!r} is a "
                    f"{type(classifier).__name__}, not a voxel_classifier stage"
                )
            self.scorers["classifier"] = classifier

    # -- latents ----------------------------------------------------------------------------------

    @property
    def voxel_data(self) -> Any:
        return self.datamodule

    def on_fit_start(self) -> None:
        if self.conditional:
            check_class_count(self.voxel_data, self.n_classes)
        self.class_names = list(self.voxel_data.families)
        trained = sorted(set(self.voxel_data.labels("train").tolist()))
        self.trained_classes = [self.class_names[i] for i in trained]
        super().on_fit_start()

    def checkpoint_extras(self) -> dict[str, Any]:
        return {"class_names": self.class_names, "trained_classes": self.trained_classes}

    def restore_extras(self, extras: Mapping[str, Any]) -> None:
        self.class_names = list(extras.get("class_names", []))
        self.trained_classes = list(extras.get("trained_classes", self.class_names))

    def class_index(self, name: str) -> int:
        """The label of the trained class ``name``; the error lists the trained classes."""
        if name not in self.trained_classes:
            unknown = "held out of training" if name in self.class_names else "unknown"
            raise UsageError(
                f"class {name!r} is {unknown}; this model's classes: "
                f"{', '.join(self.trained_classes)}"
            )
        return self.class_names.index(name)

    @torch.no_grad()
    def encode_grids(self, grids: np.ndarray | torch.Tensor, chunk: int = 64) -> torch.Tensor:
        """The VAE's posterior means ``(N, C, r, r, r)`` of grids ``(N, R, R, R)``."""
        grids = torch.as_tensor(grids)
        parts = [
            self.vae.encode(grids[i : i + chunk].to(self.device))[0]
            for i in range(0, len(grids), chunk)
        ]
        return torch.cat(parts) if parts else torch.zeros(0, *self.latent_shape)

    @torch.no_grad()
    def decode_latents(self, z: torch.Tensor, chunk: int = 64) -> torch.Tensor:
        """Occupancy probabilities ``(N, R, R, R)`` of latents ``(N, C, r, r, r)``."""
        return torch.cat(
            [torch.sigmoid(self.vae.decode(z[i : i + chunk])) for i in range(0, len(z), chunk)]
        )

    def encode_split(self, split: str) -> torch.Tensor:
        return self.encode_grids(self.voxel_data.grids(split))

    # -- evaluation -------------------------------------------------------------------------------

    @property
    def row_name(self) -> str:
        """``<objective>_class`` for the class-conditional model (``flow_class``, ...),
        ``<objective>_uncond`` for an unconditional one."""
        return f"{self.objective.row_label}_{'class' if self.conditional else 'uncond'}"

    @property
    def has_unconditional_row(self) -> bool:
        return self.conditional and self.null is not None

    def split_rows(self, split: str) -> dict[str, bool]:
        """The rows of ``split``, each with whether the classifier scores it."""
        scored = "classifier" in self.scorers  # loaded by use_evaluation_requirements
        rows: dict[str, bool] = {}
        if split == "val" or not self.conditional:
            rows[self.row_name] = scored and self.conditional
        if self.has_unconditional_row:
            rows["uncond"] = False
        if split == "val" and self.conditional:
            rows["retrieval"] = scored
        rows["vae_recon"] = scored and split == "val"
        return rows

    def eval_rows(self) -> list[str]:
        return list(self.split_rows("val"))

    def build_metric_rows(self, splits: Sequence[str]) -> None:
        self.rows = nn.ModuleDict(
            {
                split: nn.ModuleDict(
                    {row: VoxelRowMetrics(scored) for row, scored in self.split_rows(split).items()}
                )
                for split in splits
            }
        ).to(self.device)

    def on_test_epoch_start(self) -> None:
        super().on_test_epoch_start()
        for scorer in self.scorers.values():
            scorer.to(self.device)
        self._train_by_class = None

    def clouds(self, grids: torch.Tensor, seeds: Sequence[int]) -> torch.Tensor:
        """Surface clouds ``(B, eval_points, 3)`` of grids ``(B, R, R, R)`` (probabilities or
        bools), item ``i``'s samples seeded by ``seeds[i]``."""
        points = [
            grid_surface_points(g, self.eval_points, int(s))
            for g, s in zip(grids.float().cpu().numpy(), seeds, strict=True)
        ]
        return torch.from_numpy(np.stack(points)).to(self.device)

    def _correct(self, grids: torch.Tensor, labels: torch.Tensor) -> torch.Tensor | None:
        classifier = self.scorers.get("classifier")
        if classifier is None:
            return None
        return classifier.net(grids).argmax(dim=1) == labels

    def _retrieved(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """For each item a random training grid of its class, from the item's own key."""
        data = self.voxel_data
        if self._train_by_class is None:
            labels = data.labels("train")
            self._train_by_class = {int(c): np.flatnonzero(labels == c) for c in np.unique(labels)}
        rng = self.item_random(batch, split, "retrieval")
        picks = []
        for label, u in zip(
            batch["family"].tolist(), rng.rand((len(batch["family"]),)).tolist(), strict=True
        ):
            pool = self._train_by_class.get(int(label))
            if pool is None:
                raise RecipeError(
                    f"no training shape of class {data.families[label]!r} to retrieve"
                )
            picks.append(int(pool[min(int(u * len(pool)), len(pool) - 1)]))
        return torch.from_numpy(data.grids("train", picks)).to(self.device)

    @torch.no_grad()
    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        keep = batch["index"] < self.eval_shapes
        if not bool(keep.any()):
            return
        batch = {k: v[keep] for k, v in batch.items()}
        real = batch["grid"]
        labels = batch["family"].long()
        seeds = self.item_random(batch, split, "surface").seeds
        real_clouds = self.clouds(real, seeds)
        rows = self.split_rows(split)

        def record(row: str, probs: torch.Tensor) -> None:
            grids = probs >= 0.5  # every cloud from a 0/1 grid, as the real ones
            correct = self._correct(grids, labels) if rows[row] else None
            self.metric_row(split, row).update(
                self.clouds(grids, seeds), real_clouds, grids, correct
            )

        if self.row_name in rows:
            record(self.row_name, self.decode_latents(self.generate(batch, split=split)))
        if "uncond" in rows:
            z = self.generate(batch, split=split, guidance=0.0)
            record("uncond", self.decode_latents(z))
        if "retrieval" in rows:
            record("retrieval", self._retrieved(batch, split).float())
        record("vae_recon", self.decode_latents(self.encode_grids(real)))

    def on_test_epoch_end(self) -> None:
        super().on_test_epoch_end()
        if self.pictures and self.trainer.default_root_dir and self.trainer.is_global_zero:
            self._write_pictures(Path(self.trainer.default_root_dir) / "pictures")

    @torch.no_grad()
    def _write_pictures(self, folder: Path, per_class: int = 4) -> None:
        from zoo.viz.voxel_grids import plot_grid_rows

        families = self.voxel_data.families
        trained = sorted(set(self.voxel_data.labels("train").tolist()))
        rows = {}
        if self.conditional:
            for label in trained:
                rows[families[label]] = list(sample_grids(self, per_class, label=label))
        if not self.conditional or self.null is not None:
            rows["unconditional"] = list(sample_grids(self, per_class))
        path = plot_grid_rows(
            rows, folder / "voxel_ldm_samples.png",
            title=f"{self.row_name} samples, guidance scale {self.guidance_scale:g}",
        )  # fmt: skip
        log_image = getattr(self.logger, "log_image", None)
        if log_image is not None:
            log_image(key="samples", images=[str(path)])


@torch.no_grad()
def sample_grids(
    task: VoxelLDMTask,
    n: int,
    label: int | None = None,
    guidance: float | None = None,
    steps: int | None = None,
    seed: int = 0,
) -> np.ndarray:
    """``n`` generated occupancy probability grids ``(n, R, R, R)``: of class ``label`` at the
    guidance scale ``guidance`` (``None``: the task's), or unconditional (``label=None`` or
    guidance 0). Sample ``i`` draws from the key ``(seed, "sample", i)``."""
    if label is not None and not 0 <= label < task.n_classes:
        raise ValueError(f"class {label} outside [0, {task.n_classes})")
    if label is None and task.conditional:
        if task.null is None:
            raise RecipeError("this model was trained without p_uncond: give it a class")
        if guidance not in (None, 0):
            raise ValueError(f"guidance {guidance} needs a class to guide towards")
        guidance = 0.0
    index = torch.arange(n, device=task.device)
    batch = {"index": index, "family": torch.full((n,), label or 0, device=task.device)}
    z = task.generate(batch, steps=steps, split=f"user-{seed}", guidance=guidance)
    return task.decode_latents(z).cpu().numpy()
