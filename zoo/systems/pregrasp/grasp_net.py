"""The pre-grasp paper's grasp model, ``task/grasp_net``: a learned evaluator of parallel-jaw
candidates, trained on the true-shape labels of ``datamodule/grasp_views`` (or ACRONYM's), that
ranks a view's candidates and returns the best ``k``.

Training: binary cross-entropy of each candidate's success (force closure on the true mesh),
from the seen cloud in the candidate's hand frame (:mod:`zoo.models.grasp_evaluator`). A stage
may start from another's weights (``init_from``, fine-tuning) and train on another split than
``train``: ``extra`` (more real shapes) or ``generated`` (shapes a required voxel LDM generates,
labelled on their own marching-cubes mesh, the only truth there is; a cached stage of its own,
:mod:`zoo.systems.pregrasp.generated_shapes`). The experiment's recipes validate once, after
training, so that no stage picks its weights by the real val shapes.

Evaluation, on the datamodule's evaluation splits (val, ``test`` where there is one, the
held-out family): each shape's candidates are ranked and the rows
give precision@k (``p_at_k``: the share of successes among the top ``k``, by force closure),
the paper's own measure (``p10_points``: the share of the top 10 with at least ``tau`` seen
points between the jaws), and the top 10's mean normal-to-axis angle (``angle10``, degrees)
and distance from the pads' centre to the surface (``dist10``, cube units). Rows: ``model``
(this stage), every compared stage (``compare_with``: required ``grasp_net`` stages, by name),
``random`` (a seeded random order: the sampler alone), ``points`` (ranked by the points
between the jaws, the paper's score) and ``oracle`` (the successes first: the best any ranker
of these candidates can do). The table ``<split>_difference`` has a row ``model_vs_<stage>``
for each compared stage: the mean over shapes of this model's precision@k minus that stage's,
with a paired bootstrap 95 % interval (``*_low``, ``*_high``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric

from zoo.errors import RecipeError
from zoo.metrics import PrecisionAtK, rank_candidates
from zoo.models.grasp_evaluator import GraspEvaluator
from zoo.models.item_random import ItemRandom
from zoo.registry import TASKS
from zoo.tasks.evaluation_table import EvaluationTableTask
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.pictures import picture_count
from zoo.tasks.required_stages import RequiredStage

TrainSplit = Literal["train", "extra", "generated"]
#: rows every evaluation table has besides the model and the compared stages
BASELINE_ROWS = ("random", "points", "oracle")


def hand_points(
    cloud: torch.Tensor, poses: torch.Tensor, half_opening: torch.Tensor
) -> torch.Tensor:
    """The cloud ``(B, N, 3)`` in each pose's hand frame ``(B, 4, 4)`` over ``half_opening
    (B,)`` (cube units): ``(B, N, 3)``, the open pads at ``x = +-1``."""
    rotation, origin = poses[:, :3, :3], poses[:, :3, 3]
    local = torch.einsum("bji,bnj->bni", rotation, cloud - origin[:, None])
    return local / half_opening[:, None, None]


class GraspRankingRow(nn.Module):
    """One ranker's row: precision@k, the paper's points criterion, the top 10's angle and
    distance (module docstring)."""

    def __init__(self, ks: Sequence[int], tau: int) -> None:
        super().__init__()
        self.ks = tuple(ks)
        self.tau = tau
        self.precision = PrecisionAtK(self.ks)
        self.points = PrecisionAtK((10,))
        self.angle = MeanMetric()
        self.distance = MeanMetric()

    def update(
        self, scores: torch.Tensor, batch: Mapping[str, torch.Tensor], tiebreak: torch.Tensor
    ) -> None:
        """One batch of shapes: ``scores (B, C)`` of their slots, ``tiebreak (B, C)`` the order
        among equal scores (:func:`~zoo.metrics.rank_candidates`)."""
        mask, index = batch["mask"], batch["index"]
        self.precision.update(scores, batch["success"], mask, index, tiebreak)
        self.points.update(scores, batch["between"] >= self.tau, mask, index, tiebreak)
        top = rank_candidates(scores, mask, tiebreak)[:, :10]
        keep = torch.gather(mask, 1, top)
        for metric, key in ((self.angle, "normal_angle"), (self.distance, "surface_distance")):
            values = torch.gather(batch[key].float(), 1, top)[keep]
            values = values[torch.isfinite(values)]
            if len(values):
                metric.update(values)

    def compute(self) -> dict[str, float]:
        out = {
            f"p_at_{k}": float(v)
            for k, v in zip(self.ks, self.precision.compute().reshape(-1), strict=True)
        }
        out["p10_points"] = float(self.points.compute().reshape(-1)[0])
        out["angle10"] = float(self.angle.compute()) if self.angle.update_count else float("nan")
        out["dist10"] = (
            float(self.distance.compute()) if self.distance.update_count else float("nan")
        )
        return out

    def reset(self) -> None:
        for m in (self.precision, self.points, self.angle, self.distance):
            m.reset()


@TASKS.register("grasp_net")
class GraspNetTask(EvaluationTableTask):
    """A grasp evaluator trained on true-shape labels (module docstring).

    Args:
        evaluator: the network (``grasp_evaluator/pointnet``).
        points: cloud points the network sees a candidate (the first of the stored cloud in
            evaluation, a random subset in training).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        train_on: the split training items come from: ``train``, ``extra`` or ``generated``.
        init_from: a required ``grasp_net`` stage whose weights this stage starts from.
        compare_with: required ``grasp_net`` stages evaluated as rows beside this one.
        generator_stage: the required voxel LDM stage that generates shapes (``train_on:
            generated``).
        generated_shapes: shapes generated, split evenly over the LDM's trained classes.
        guidance_scale: the classifier-free guidance scale of the generation.
        generation_steps: the sampler's steps a generated shape.
        generation_batch: shapes generated at a time.
        ks: the ``k`` of precision@k.
        tau: seen points between the jaws that the paper's criterion asks.
        pictures: val shapes pictured with their top-5 grasps after the evaluation.
    """

    datamodule_needs = ("use_generated", "split")
    datamodule_reads = "grasp views (datamodule/grasp_views or datamodule/acronym)"

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "points=32",
        "evaluator.point_channels=[8,16]",
        "evaluator.head_channels=[8]",
        "generated_shapes=3",
        "generation_steps=2",
        "generation_batch=2",
    )
    #: the setting that switches this task's pictures off
    pictures_off = "pictures=0"

    stage = "grasp_net"
    monitor = "val/loss"
    summary_keys = ("train/loss", "val/loss", "val/p_at_5")
    row_name = "model"

    def __init__(
        self,
        evaluator: GraspEvaluator,
        points: int = 512,
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        train_on: TrainSplit = "train",
        init_from: str | None = None,
        compare_with: Sequence[str] = (),
        generator_stage: str | None = None,
        generated_shapes: int = 500,
        guidance_scale: float = 2.0,
        generation_steps: int = 50,
        generation_batch: int = 16,
        ks: Sequence[int] = (1, 5, 10),
        tau: int = 50,
        pictures: int | bool = 4,
    ) -> None:
        super().__init__()
        if train_on not in ("train", "extra", "generated"):
            raise RecipeError(f"task.train_on must be train, extra or generated, got {train_on!r}")
        if train_on == "generated" and not generator_stage:
            raise RecipeError(
                "task.train_on: generated needs task.generator_stage, the required voxel LDM "
                "stage (`requires: {ldm: grasp_ldm_class.yaml}`, generator_stage: ldm)"
            )
        if points < 1 or not ks or min(ks) < 1:
            raise RecipeError("task.points and every task.ks must be >= 1")
        if generated_shapes < 1 or generation_batch < 1 or generation_steps < 1:
            raise RecipeError(
                "task.generated_shapes, generation_batch and generation_steps must be >= 1"
            )
        self.evaluator = evaluator
        self.points = points
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.train_on = train_on
        self.init_from = init_from
        self.compare_with = list(compare_with)
        self.generator_stage = generator_stage
        self.generated_shapes = generated_shapes
        self.guidance_scale = guidance_scale
        self.generation_steps = generation_steps
        self.generation_batch = generation_batch
        self.ks = tuple(int(k) for k in ks)
        self.tau = tau
        self.pictures = picture_count(pictures, 4)
        #: the gripper's opening in metres, from the data (saved with the checkpoint)
        self.opening_m = 0.08
        #: the compared stages' evaluators (not submodules: their weights stay in their runs)
        self.compared: dict[str, GraspEvaluator] = {}
        self.val_loss = MeanMetric()
        self.val_precision = PrecisionAtK((5,))
        #: the table's columns, ↑ or ↓ (the differences' bounds too)
        self.higher_is_better = {
            **{f"p_at_{k}{end}": True for k in self.ks for end in ("", "_low", "_high")},
            "p10_points": True, "angle10": False, "dist10": None, "loss": False,
        }  # fmt: skip

    # -- stages -----------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        if self.train_on == "extra" and not getattr(datamodule, "config", {}).get("n_extra"):
            raise RecipeError("task.train_on: extra needs data.n_extra > 0")

    def required_stages(self) -> list[RequiredStage]:
        """The grasp net it starts from (``init_from``, fine-tuned), the voxel LDM that generates
        its training shapes (``generator_stage``) and the compared grasp nets' evaluators
        (``compare_with``, frozen, needed again by each evaluation)."""
        from zoo.systems.voxel_ldm.ldm import VoxelLDMTask

        add = "; add it to requires:"
        rows = []
        if self.init_from:
            rows.append(
                RequiredStage(
                    self.init_from, GraspNetTask, "weights", into="evaluator",
                    prefix="evaluator.", frozen=False, missing=f"task.init_from names it{add}",
                )
            )  # fmt: skip
        if self.generator_stage:
            rows.append(
                RequiredStage(
                    self.generator_stage, VoxelLDMTask, "checkpoint",
                    missing=f"task.generator_stage names it{add}",
                )
            )  # fmt: skip
        rows += [
            RequiredStage(
                stage, GraspNetTask, "task", into="compared", key=stage, part="evaluator",
                evaluation=True, missing=f"task.compare_with names it{add}",
            )
            for stage in self.compare_with
        ]  # fmt: skip
        return rows

    def checkpoint_extras(self) -> dict[str, Any]:
        return {"opening_m": self.opening_m}

    def restore_extras(self, extras: Mapping[str, Any]) -> None:
        self.opening_m = float(extras.get("opening_m", self.opening_m))

    def on_fit_start(self) -> None:
        data = self.datamodule
        self.opening_m = float(data.settings.opening_m)
        if self.train_on == "generated":
            from zoo.systems.pregrasp.generated_shapes import generated_shapes

            data.use_generated(*generated_shapes(
                Path(self.required_checkpoints[self.generator_stage]), self.generated_shapes,
                self.guidance_scale, self.generation_steps, self.generation_batch, self.seed,
            ))  # fmt: skip
        else:
            data.train_split = self.train_on

    # -- scoring ----------------------------------------------------------------------------------

    def half_opening(self, scale: torch.Tensor) -> torch.Tensor:
        """Half the opening in cube units, ``(B,)`` from each object's ``scale (B,)``."""
        return scale.float() * self.opening_m / 2

    def score_candidates(
        self,
        cloud: torch.Tensor,
        poses: torch.Tensor,
        scale: torch.Tensor,
        evaluator: GraspEvaluator | None = None,
        chunk: int = 256,
    ) -> torch.Tensor:
        """Logits ``(B, C)`` of every candidate ``poses (B, C, 4, 4)`` of the shapes' clouds
        ``(B, N, 3)`` (the first :attr:`points` of each)."""
        net = evaluator or self.evaluator
        B, C = poses.shape[:2]
        cloud = cloud[:, : self.points].float()
        flat_cloud = cloud[:, None].expand(B, C, *cloud.shape[1:]).reshape(B * C, -1, 3)
        flat_poses = poses.float().reshape(B * C, 4, 4)
        half = self.half_opening(scale)[:, None].expand(B, C).reshape(-1)
        out = [
            net(hand_points(flat_cloud[i : i + chunk], flat_poses[i : i + chunk],
                            half[i : i + chunk]))
            for i in range(0, B * C, chunk)
        ]  # fmt: skip
        return torch.cat(out).view(B, C)

    # -- training ---------------------------------------------------------------------------------

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        cloud = batch["cloud"]
        pick = torch.rand(cloud.shape[:2], device=cloud.device).argsort(dim=1)[:, : self.points]
        cloud = torch.gather(cloud, 1, pick[..., None].expand(-1, -1, 3))
        points = hand_points(
            cloud.float(), batch["pose"].float(), self.half_opening(batch["scale"])
        )
        loss = F.binary_cross_entropy_with_logits(self.evaluator(points), batch["label"].float())
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(cloud))
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        logits = self.score_candidates(batch["cloud"], batch["poses"], batch["scale"])
        mask = batch["mask"]
        if mask.any():
            loss = F.binary_cross_entropy_with_logits(logits[mask], batch["success"][mask].float())
            self.val_loss.update(loss, int(mask.sum()))
        self.val_precision.update(logits, batch["success"], mask, batch["index"])
        self.log("val/loss", self.val_loss, on_epoch=True)

    def on_validation_epoch_end(self) -> None:
        self.log("val/p_at_5", self.val_precision.compute().reshape(-1)[0])
        self.val_precision.reset()

    # -- evaluation -------------------------------------------------------------------------------

    def eval_rows(self) -> list[str]:
        return ["model", *self.compare_with, *BASELINE_ROWS]

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        return GraspRankingRow(self.ks, self.tau)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        cloud, poses, scale = batch["cloud"], batch["poses"], batch["scale"]
        # equal scores (the points row's counts, the oracle's successes) in a seeded random
        # order, the same for every row: the slots' order (seen pairs first) credits no one
        ties = ItemRandom.of(self.seed, split, "ties", batch["index"]).rand(poses.shape[:2])
        ties = ties.to(self.device)
        rows = {"model": self.score_candidates(cloud, poses, scale)}
        for stage, net in self.compared.items():
            rows[stage] = self.score_candidates(cloud, poses, scale, evaluator=net.to(self.device))
        rng = ItemRandom.of(self.seed, split, "random ranking", batch["index"])
        rows["random"] = rng.rand(poses.shape[:2]).to(self.device)
        rows["points"] = batch["between"].float()
        rows["oracle"] = batch["success"].float()
        for row, scores in rows.items():
            self.metric_row(split, row).update(scores, batch, ties)

    def on_test_epoch_end(self) -> None:
        super().on_test_epoch_end()
        for split, rows in self.rows.items():
            with rows["model"].precision.sync_context():  # every process's shapes
                mine = rows["model"].precision.per_shape().cpu().numpy()
            for stage in self.compare_with:
                with rows[stage].precision.sync_context():
                    theirs = rows[stage].precision.per_shape().cpu().numpy()
                for j, k in enumerate(self.ks):
                    self.log_paired_difference(split, stage, f"p_at_{k}", mine[:, j], theirs[:, j])

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """The model's top 5 on the first :attr:`pictures` shapes of the first reported split
        (test), and on as many of the generated shapes it trained on (their own meshes are their
        truth)."""
        from zoo.systems.pregrasp.grasps_on_meshes import draw_grasps

        data = self.datamodule
        paths = []
        for split in [s for s in (data.eval_splits[0], "generated") if s in data.splits]:
            a = data.split(split).arrays
            for i in range(min(self.pictures, len(a["cloud"]))):
                mesh = data.true_mesh(split, i)
                scale = float(a["scale"][i])
                with torch.no_grad():
                    scores = self.score_candidates(
                        torch.from_numpy(a["cloud"][i : i + 1]).to(self.device),
                        torch.from_numpy(a["poses"][i : i + 1]).to(self.device),
                        torch.tensor([scale], device=self.device),
                    )[0].cpu().numpy()  # fmt: skip
                top = np.argsort(-np.where(a["mask"][i], scores, -np.inf), kind="stable")[:5]
                top = top[a["mask"][i][top]]
                paths.append(draw_grasps(
                    folder / f"grasps_{split}_{i:04d}.png", mesh, a["cloud"][i], a["poses"][i][top],
                    a["success"][i][top], data.settings.gripper(scale),
                    f"{split} shape {i}: the model's top {len(top)}",
                ))  # fmt: skip
        return {"grasps": paths}
