"""The pre-grasp paper's voxel VAE stage, ``task/voxel_vae``: weighted BCE + KL on occupancy grids."""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric

from zoo.errors import RecipeError
from zoo.metrics import OccupancyIoU
from zoo.models.voxel_vae import VoxelVAE
from zoo.registry import TASKS
from zoo.tasks.base import Task, log_eval_metric
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.pictures import picture_count

#: what the voxel tasks read of their datamodule's class (their ``datamodule_needs``), and the
#: data that has it (their ``datamodule_reads``)
VOXEL_DATA_MEMBERS = ("grids", "labels", "families")
VOXEL_DATA_READS = "occupancy grids with their classes (datamodule/voxels)"


def check_voxel_data(datamodule: object, task: str, resolution: int) -> None:
    """Refuse voxel data of another resolution than the task's."""
    data_resolution = getattr(datamodule, "resolution", resolution)
    if data_resolution != resolution:
        raise RecipeError(
            f"task/{task} is built for {resolution}^3 grids but data.resolution is "
            f"{data_resolution}; make them agree"
        )


def weighted_bce(logits: torch.Tensor, grid: torch.Tensor, occupied_weight: float) -> torch.Tensor:
    """Binary cross-entropy averaged over voxels, occupied voxels weighted ``occupied_weight``
    (sparse occupancy: most voxels are empty)."""
    target = grid.to(logits.dtype)
    weight = 1 + (occupied_weight - 1) * target
    return F.binary_cross_entropy_with_logits(logits, target, weight=weight)


@TASKS.register("voxel_vae")
class VoxelVAETask(Task):
    """Train the pre-grasp paper's 3D convolutional VAE (``vae/voxel``) on occupancy grids.

    Loss: BCE of the decoded grid, occupied voxels weighted ``occupied_weight``, plus
    ``kl_weight`` times the KL summed over the latent's elements (averaged over shapes).

    Metrics per split (``val``, ``heldout``): ``iou`` of the reconstruction (the ceiling of the
    latent diffusion), ``bce`` (unweighted), ``kl``, ``loss``, and ``parameters`` (the VAE's).

    Args:
        vae: the ``vae/voxel`` node.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        kl_weight: weight of the KL term.
        occupied_weight: weight of an occupied voxel in the BCE (1: unweighted).
        pictures: after the final evaluation, picture this many shapes of each evaluated
            split beside their reconstructions in the run's ``pictures/`` (0: none).
    """

    datamodule_needs = VOXEL_DATA_MEMBERS
    datamodule_reads = VOXEL_DATA_READS

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "vae.resolution=16",
        "vae.channels=[8,16,16]",
    )

    stage = "voxel_vae"
    summary_keys = ("train/loss", "val/loss", "val/iou")
    higher_is_better = {"iou": True, "bce": False, "kl": False, "loss": False, "parameters": False}

    def __init__(
        self,
        vae: VoxelVAE,
        lr: float = 2e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        kl_weight: float = 1e-5,
        occupied_weight: float = 2.0,
        pictures: int | bool = 4,
    ) -> None:
        super().__init__()
        if not isinstance(vae, VoxelVAE):
            raise RecipeError(f"task/voxel_vae trains a vae/voxel, got {type(vae).__name__}")
        if occupied_weight <= 0 or kl_weight < 0:
            raise RecipeError("task.occupied_weight must be > 0 and task.kl_weight >= 0")
        self.vae = vae
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.kl_weight = kl_weight
        self.occupied_weight = occupied_weight
        self.pictures = picture_count(pictures, 4)
        self.eval_metrics = nn.ModuleDict()

    @property
    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.vae.parameters())

    def check_compatible(self, datamodule) -> None:
        check_voxel_data(datamodule, "voxel_vae", self.vae.resolution)

    def losses(self, grid: torch.Tensor, sample: bool) -> dict[str, torch.Tensor]:
        mu, logvar = self.vae.encode(grid)
        z = self.vae.sample_posterior(mu, logvar) if sample else mu
        logits = self.vae.decode(z)
        bce = weighted_bce(logits, grid, self.occupied_weight)
        kl = self.vae.kl(mu, logvar).mean()
        return {"loss": bce + self.kl_weight * kl, "weighted_bce": bce, "kl": kl, "logits": logits}

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        out = self.losses(batch["grid"], sample=True)
        n = len(batch["grid"])
        self.log_dict(
            {"train/loss": out["loss"], "train/kl": out["kl"]}, on_epoch=True, prog_bar=True,
            batch_size=n,
        )  # fmt: skip
        return out["loss"]

    # -- evaluation -------------------------------------------------------------------------------

    def _evaluate(self, batch: dict[str, torch.Tensor], split: str) -> None:
        grid = batch["grid"]
        n = len(grid)
        out = self.losses(grid, sample=False)
        bce = F.binary_cross_entropy_with_logits(out["logits"], grid.to(out["logits"].dtype))
        for name, value in (("loss", out["loss"]), ("bce", bce), ("kl", out["kl"])):
            log_eval_metric(self, f"{split}/{name}", MeanMetric, value, n)
        log_eval_metric(self, f"{split}/iou", OccupancyIoU, torch.sigmoid(out["logits"]), grid)

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._evaluate(batch, "val")

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        self._evaluate(batch, self.trainer.datamodule.eval_splits[dataloader_idx])

    def on_test_epoch_end(self) -> None:
        for split in self.trainer.datamodule.eval_splits:
            self.log(f"{split}/parameters", float(self.parameter_count), add_dataloader_idx=False)

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        from zoo.systems.voxel_ldm.voxel_grids import plot_grid_rows

        data = self.trainer.datamodule
        rows = {}
        for split in data.eval_splits:
            grids = data.grids(split, range(min(self.pictures, len(data.labels(split)))))
            truth = torch.from_numpy(grids).to(self.device)
            recon = torch.sigmoid(self.vae.decode(self.vae.encode(truth)[0])).cpu().numpy()
            rows[f"{split}: truth"] = list(grids)
            rows[f"{split}: VAE"] = list(recon)
        path = plot_grid_rows(rows, folder / "voxel_vae_reconstructions.png",
                              title=f"vae/voxel ({self.vae.variant}) reconstructions")  # fmt: skip
        return {"reconstructions": [path]}
