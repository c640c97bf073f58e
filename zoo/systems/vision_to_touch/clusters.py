"""The Vision2Touch paper's visual-tactile clusters, ``task/vt_clusters``: Deep Adaptive Clustering
(DAC, Chang et al. 2017) of joint image-and-touch embeddings, in a stage of its own that the GAN
requires and reuses by hash.

DAC, as the paper uses it (Sec. 3.2): the joint network's softmax outputs are the label features
``l``; pairs of a batch are compared by cosine ``sᵢⱼ = lᵢ·lⱼ / (|lᵢ| |lⱼ|)``; a pair is taken as
"same cluster" when ``sᵢⱼ > u(λ)``, "different" when ``sᵢⱼ < ℓ(λ)``, and left out otherwise; the
loss is the binary cross-entropy of ``sᵢⱼ`` against those labels. DAC's schedule,
``u = 0.95 - λ`` and ``ℓ = 0.455 + 0.1 λ``, widens the selected pairs as ``λ`` grows with the
training progress, from 0 to 0.45 at ``max_steps`` (where ``u`` and ``ℓ`` meet at 0.5).

Two additions, both documented departures from DAC:

- ``balance``: the label features start near uniform, where every pair looks alike and DAC
  collapses into one cluster; ``balance × (log K - H(mean l))`` keeps the batch's clusters in
  use (``0`` is DAC as published), and ``sharpness`` scales the logits so that the first
  pairs selected follow the inputs (with both, DAC on the built-in properties alone finds the
  material types: adjusted Rand index 0.96 against k-means' 0.96; at sharpness 1, 0.06).
- the image head (:class:`~zoo.models.visual_tactile_clusters.VisualTactileClusters`): trained
  beside DAC with the cross-entropy of the joint network's clusters, it predicts a material's
  cluster from the image alone, which is all the GAN has at test time.

Logged: ``val/head_agreement`` (the head predicts the joint cluster), ``val/clusters_used``,
``val/type_ari`` (the adjusted Rand index of the clusters against the material types: how much
the unsupervised clusters follow the types; never used for training).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from sklearn.metrics import adjusted_rand_score
from torch import nn
from torchmetrics import CatMetric, MeanMetric

from zoo.errors import RecipeError
from zoo.models.visual_tactile_clusters import VisualTactileClusters
from zoo.registry import TASKS
from zoo.systems.vision_to_touch.surface_data import MEMBERS as SURFACE_DATA_MEMBERS
from zoo.systems.vision_to_touch.surface_data import READS as SURFACE_DATA_READS
from zoo.systems.vision_to_touch.surface_data import check_surface_data
from zoo.tasks.base import Task
from zoo.tasks.lr_schedule import LRSchedule

#: λ at the end of training: ``0.95 - λ = 0.455 + 0.1 λ``
LAMBDA_END = 0.45


def dac_thresholds(progress: float) -> tuple[float, float]:
    """``(u, ℓ)`` at a training progress in [0, 1] (module docstring)."""
    lam = LAMBDA_END * min(max(progress, 0.0), 1.0)
    return 0.95 - lam, 0.455 + 0.1 * lam


def dac_loss(logits: torch.Tensor, upper: float, lower: float) -> torch.Tensor:
    """DAC's pairwise loss of ``(B, K)`` logits (module docstring); 0 when no pair is selected."""
    features = F.normalize(F.softmax(logits, dim=1), dim=1)
    sim = (features @ features.T).clamp(1e-7, 1 - 1e-7)
    same, different = sim.detach() > upper, sim.detach() < lower
    off_diagonal = ~torch.eye(len(sim), dtype=torch.bool, device=sim.device)
    chosen = (same | different) & off_diagonal
    if not chosen.any():
        return sim.sum() * 0
    return F.binary_cross_entropy(sim[chosen], same[chosen].to(sim.dtype))


def balance_loss(logits: torch.Tensor) -> torch.Tensor:
    """``log K - H(mean softmax)``: 0 when the batch uses every cluster equally."""
    mean = F.softmax(logits, dim=1).mean(0)
    return math.log(logits.shape[1]) + (mean * mean.clamp_min(1e-12).log()).sum()


class ClusterRow(nn.Module):
    """A split's cluster metrics: head agreement, clusters used, ARI against the types."""

    def __init__(self) -> None:
        super().__init__()
        self.agreement = MeanMetric()
        self.assigned = CatMetric()
        self.types = CatMetric()

    def update(self, joint: torch.Tensor, head: torch.Tensor, types: torch.Tensor) -> None:
        self.agreement.update((joint == head).float())
        self.assigned.update(joint.float())
        self.types.update(types.float())

    def compute(self) -> dict[str, float]:
        assigned = self.assigned.compute().long().flatten().cpu().numpy()
        types = self.types.compute().long().flatten().cpu().numpy()
        return {
            "head_agreement": float(self.agreement.compute()),
            "clusters_used": float(len(set(assigned.tolist()))),
            "type_ari": float(adjusted_rand_score(types, assigned)),
        }

    def reset(self) -> None:
        for m in (self.agreement, self.assigned, self.types):
            m.reset()


@TASKS.register("vt_clusters")
class VisualTactileClusterTask(Task):
    """DAC clusters of (image, tactile properties) and an image-only head (module docstring).

    Args:
        clusters: ``K``.
        properties: tactile properties a material (the data's).
        channels: widths of the image trunks.
        hidden: width of the tactile MLP and the joint layer.
        sharpness: the joint logits' scale (:class:`VisualTactileClusters`).
        balance: weight of the cluster-balance term (0: DAC as published).
        head_weight: weight of the head's cross-entropy.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
    """

    datamodule_needs = SURFACE_DATA_MEMBERS
    datamodule_reads = SURFACE_DATA_READS

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "channels=[4,4]",
        "hidden=8",
    )

    stage = "clusters"
    # a collapse into one cluster would score 1: the recipe validates once, at the end
    monitor = "val/head_agreement"
    monitor_mode = "max"
    summary_keys = ("train/loss", "val/head_agreement", "val/clusters_used", "val/type_ari")
    higher_is_better = {"head_agreement": True, "clusters_used": True, "type_ari": True}

    def __init__(
        self,
        clusters: int = 8,
        properties: int = 15,
        channels: Sequence[int] = (16, 32, 64),
        hidden: int = 64,
        sharpness: float = 30.0,
        balance: float = 0.1,
        head_weight: float = 1.0,
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
    ) -> None:
        super().__init__()
        self.model = VisualTactileClusters(clusters, properties, channels, hidden, sharpness)
        self.clusters = clusters
        self.properties = properties
        self.balance = balance
        self.head_weight = head_weight
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.val_row = ClusterRow()
        self.rows = nn.ModuleDict()

    def check_compatible(self, datamodule: object) -> None:
        check_surface_data(datamodule, "vt_clusters")
        found = len(datamodule.property_names)
        if found != self.properties:
            raise RecipeError(
                f"task/vt_clusters takes {self.properties} properties but the data has {found}; "
                f"set task.properties: {found}"
            )

    def on_fit_start(self) -> None:
        if self.trainer.max_steps is None or self.trainer.max_steps <= 0:
            raise RecipeError(
                "task/vt_clusters widens DAC's thresholds over trainer.max_steps; set "
                "trainer.max_steps (an epoch count alone gives no schedule)"
            )
        train = torch.as_tensor(self.trainer.datamodule.targets("train"), dtype=torch.float32)
        self.model.set_property_statistics(train.to(self.device))

    def progress(self) -> float:
        max_steps = self.trainer.max_steps if self._trainer is not None else -1
        return self.global_step / max_steps if max_steps and max_steps > 0 else 1.0

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        images, values = batch["image"], batch["target"]
        joint = self.model.joint_logits(images, values)
        upper, lower = dac_thresholds(self.progress())
        loss = dac_loss(joint, upper, lower) + self.balance * balance_loss(joint)
        head = self.model.head_logits(images)
        loss = loss + self.head_weight * F.cross_entropy(head, joint.argmax(1).detach())
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(images))
        return loss

    def _update(self, row: ClusterRow, batch: dict[str, torch.Tensor]) -> None:
        images = batch["image"]
        row.update(
            self.model.assign(images, batch["target"]), self.model.predict(images), batch["type"]
        )

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._update(self.val_row, batch)

    def on_validation_epoch_end(self) -> None:
        for name, value in self.val_row.compute().items():
            self.log(f"val/{name}", value)
        self.val_row.reset()

    def setup(self, stage: str) -> None:
        if stage == "test" and self._trainer is not None and self.trainer.datamodule is not None:
            splits = self.trainer.datamodule.eval_splits
            self.rows = nn.ModuleDict({s: ClusterRow() for s in splits}).to(self.device)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        self._update(self.rows[self.trainer.datamodule.eval_splits[dataloader_idx]], batch)

    def on_test_epoch_end(self) -> None:
        for split, row in self.rows.items():
            for name, value in row.compute().items():
                self.log(f"{split}/{name}", value, add_dataloader_idx=False)
            row.reset()
