"""Conditional latent flow matching (``task/latent_flow``): shapes from grasps, the paper's Sec.
III-D.

A frozen occupancy VAE (from the required ``vae`` stage) maps shapes to latents; a denoiser
learns, under an objective, to generate those latents from a grasp's condition; decoding a
generated latent on a grid gives the shape estimate. The evaluation puts the model beside the
VAE's own reconstruction (the ceiling), a random training latent (knows nothing of the grasp)
and the training shape whose surface lies closest to the grasp's contacts (retrieval).

The generic parts (denoiser, objective, standardisation, sampling, optimiser, evaluation rows)
are :class:`~zoo.tasks.latent_generative.LatentGenerativeTask`'s; this module adds the VAE, the
grasp condition with its warm-init source, and the shape evaluation.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch import nn

from zoo.errors import RecipeError
from zoo.metrics import OccupancyIoU
from zoo.models.condition import Condition, Conditioner
from zoo.models.conditioners import LatentConditioner
from zoo.models.denoisers import Denoiser
from zoo.models.item_random import Random
from zoo.models.objectives import Objective
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes
from zoo.registry import TASKS, Factory
from zoo.systems.shape_from_grasp.estimate_figures import ShapeEstimateFigures
from zoo.systems.shape_from_grasp.refine import refine_latents, touch_constraints
from zoo.systems.shape_from_grasp.retrieval import ContactRetrieval
from zoo.systems.shape_from_grasp.shape_data import MEMBERS as SHAPE_DATA_MEMBERS
from zoo.systems.shape_from_grasp.shape_data import READS as SHAPE_DATA_READS
from zoo.systems.shape_from_grasp.shape_data import ShapeData
from zoo.systems.shape_from_grasp.shape_metrics import HIGHER_IS_BETTER, PAIRED, ShapeRowMetrics
from zoo.systems.shape_from_grasp.touches import (
    TOUCH_KEYS,
    draw_touches,
    gather_touches,
    touch_keys_read,
    union_of_touches,
)
from zoo.systems.shape_from_grasp.vae import VAETask
from zoo.tasks.latent_generative import LatentGenerativeTask
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.pictures import picture_count
from zoo.tasks.required_stages import RequiredStage


@TASKS.register("latent_flow")
class LatentFlowTask(LatentGenerativeTask):
    """Generate VAE latents from grasp conditions; estimate shapes by decoding them.

    Args:
        vae: the VAE's architecture (link it: ``${requires.vae.task.vae}``); its weights come
            from the required ``vae`` stage and stay frozen.
        denoiser: the denoiser node; the task supplies its sizes (the VAE's latent size as
            ``dim``, the conditioner's width as ``cond_dim``).
        objective: the objective node (``flow_matching``, ``ddpm``, ``edm`` or ``regression``).
        conditioner: the grasp encoder node (``null``: unconditional generation, the paper's
            Table II; evaluation then reports the generative metrics only); the task supplies
            the VAE's ``latent_dim`` to the encoders that take one.
        source: ``gaussian`` (standard normal source) or ``warm`` (source mean = the
            conditioner's VAE encoding of the contacts, the paper's warm init).
        warm_sigma: standard deviation around the warm-init mean (in normalised latent units).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (:mod:`zoo.tasks.lr_schedule`).
        warmup_steps: steps of the learning rate's linear warmup.
        sample_temperature: the source noise's scale at sampling (1: as trained; an
            evaluation setting, like ``sample_steps``).
        sample_steps: sampler steps at validation and evaluation.
        iou_shapes: val shapes whose estimates are decoded at each validation.
        chamfer_points: surface samples per estimated mesh for the Chamfer distance.
        compare_with: required flow stages evaluated beside this one, on the same grasps
            (e.g. the warm-init variant).
        pictures: val shapes pictured after the evaluation.
        eval_shapes: shapes of each split evaluated (``null``: all).
        batch_size: this stage's batch size (``null``: the data node's, which it shares with
            the VAE stage through the link).
        baselines: evaluate the baseline rows (VAE reconstruction, random training latent,
            nearest training shape) beside the model.
        probability_samples: latents sampled for each pictured val shape; their mean decoded
            occupancy is pictured beside the estimates (the paper's Fig. 5; 0: none).
        touches: the most touches of one shape a training condition unites
            (:mod:`zoo.systems.shape_from_grasp.touches`): each training item draws ``k`` from 1 to
            min(``touches``, its shape's grasps); 1: one grasp, as the paper. Validation and
            the evaluation table condition on one grasp.
        candidate_touches: touches from ``zoo touches``' fixed candidate poses executed on each
            training shape (:mod:`zoo.systems.shape_from_grasp.touch_data`; made once, cached)
            and drawn by training touch sets beside its stored grasps, any of them first; 0:
            the stored grasps alone. Needs ``touches`` > 1 and data with meshes.
        refine_steps: Adam steps of contact-consistent refinement on every sampled latent
            (:mod:`zoo.systems.shape_from_grasp.refine`) in the evaluation's ``<model>_refined`` row
            and in ``zoo sample``; 0: none (an evaluation setting).
        refine_lr: the refinement's step size, in units of the training latents' spread.
        refine_prior: weight of the refinement's pull towards the sample.
        refine_offset: distance of the solid and the empty point from each contact.

    Latents are standardised per dimension with the training set's mean and standard
    deviation (saved with the model), so that one source scale suits every VAE.
    """

    datamodule_needs = SHAPE_DATA_MEMBERS
    datamodule_reads = SHAPE_DATA_READS

    #: the setting that switches this task's pictures off
    pictures_off = "pictures=0"

    stage = "flow"
    summary_keys = ("train/loss", "val/loss", "val/iou")
    higher_is_better = HIGHER_IS_BETTER
    frozen = ("vae",)

    def __init__(
        self,
        vae: OccupancyVAE,
        denoiser: Factory[Denoiser],
        objective: Objective,
        conditioner: Factory[Conditioner] | None,
        source: Literal["gaussian", "warm"] = "gaussian",
        warm_sigma: float = 1.0,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        sample_temperature: float = 1.0,
        sample_steps: int = 10,
        iou_shapes: int = 32,
        chamfer_points: int = 2048,
        compare_with: list[str] | None = None,
        pictures: int | bool = 4,
        eval_shapes: int | None = None,
        batch_size: int | None = None,
        baselines: bool = True,
        probability_samples: int = 24,
        touches: int = 1,
        candidate_touches: int = 0,
        refine_steps: int = 0,
        refine_lr: float = 0.05,
        refine_prior: float = 1.0,
        refine_offset: float = 0.02,
    ) -> None:
        super().__init__(
            latent_shape=(vae.latent_dim,),
            denoiser=denoiser,
            objective=objective,
            conditioner=conditioner,
            conditioner_args={"latent_dim": vae.latent_dim},
            lr=lr,
            weight_decay=weight_decay,
            sample_steps=sample_steps,
            compare_with=compare_with,
            batch_size=batch_size,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            sample_temperature=sample_temperature,
        )
        self.vae = vae.requires_grad_(False).eval()
        self.source = source
        self.warm_sigma = warm_sigma
        self.iou_shapes = iou_shapes
        self.chamfer_points = chamfer_points
        self.pictures = picture_count(pictures, 4)
        self.eval_shapes = eval_shapes
        self.baselines = baselines
        self.probability_samples = probability_samples
        if self.has_latent_condition:
            self.conditioner.bind_vae(self.vae)
        if source == "warm" and not self.has_latent_condition:
            raise ValueError(
                "source: warm needs a conditioner with a VAE latent (e.g. vae_contacts)"
            )
        self._cond_latents: dict[str, torch.Tensor] = {}
        self.val_iou = OccupancyIoU()
        if touches < 1 or refine_steps < 0:
            raise ValueError(
                f"need touches >= 1 and refine_steps >= 0, got {touches}, {refine_steps}"
            )
        if touches > 1 and touch_keys_read(self.conditioner) is None:
            reads = sorted(getattr(self.conditioner, "batch_keys", ())) or "nothing"
            raise RecipeError(
                f"task.touches={touches} unites contacts and free space; the conditioner "
                f"reads {reads}: use conditioner/pointnet on contacts"
            )
        if candidate_touches < 0 or (candidate_touches and touches < 2):
            raise RecipeError(
                f"task.candidate_touches={candidate_touches} adds touches to training touch "
                f"sets: it needs task.touches >= 2 (got {touches}) and must be >= 0"
            )
        self.touches = touches
        self.candidate_touches = candidate_touches
        self._touch_arrays: dict[str, np.ndarray] | None = None
        self.refine_steps = refine_steps
        self.refine_lr = refine_lr
        self.refine_prior = refine_prior
        self.refine_offset = refine_offset

    @property
    def has_latent_condition(self) -> bool:
        """Whether the conditioner encodes grasps to a VAE latent (the warm-init mean)."""
        return isinstance(self.conditioner, LatentConditioner)

    @property
    def source_name(self) -> str:
        return self.source

    @property
    def shape_data(self) -> ShapeData:
        return self.datamodule

    # -- stages ----------------------------------------------------------------------------------

    def required_stages(self) -> list[RequiredStage]:
        """The occupancy VAE (stage ``vae``, frozen), then the compared stages."""
        vae = RequiredStage(
            "vae", VAETask, "weights", into="vae", prefix="vae.",
            missing="add `requires: {vae: <vae recipe>}` (recipes/vae_occupancy.yaml)",
        )  # fmt: skip
        return [vae, *super().required_stages()]

    # -- latents and conditions -------------------------------------------------------------------

    def encode_split(self, split: str) -> torch.Tensor:
        arrays = self.shape_data.split_arrays(split, ("points", "occ"))
        return encode_shapes(self.vae, arrays["points"], arrays["occ"], self.device)

    @torch.no_grad()
    def _grasp_latents(self, split: str, chunk: int = 512) -> torch.Tensor:
        """The conditioner's latent of every grasp of a split, ``(S, G, D)``, computed once;
        grasp ``g`` of shape ``s`` draws its random numbers (the fill points) from its own key
        ``(seed, split, "condition", s, g)``, so its latent does not depend on when it is
        computed (a resumed run gets the uninterrupted run's) or by which process."""
        if split not in self._cond_latents:
            keys = self.conditioner.batch_keys
            a = self.shape_data.split_arrays(split, ("grasp_mask", *keys))
            S, G = a["grasp_mask"].shape
            flat = {k: torch.from_numpy(a[k].reshape(S * G, *a[k].shape[2:])) for k in keys}
            shape, grasp = torch.arange(S).repeat_interleave(G), torch.arange(G).repeat(S)
            parts = []
            for i in range(0, S * G, chunk):
                items = {"index": shape[i : i + chunk], "grasp": grasp[i : i + chunk]}
                rng = self.item_random(items, split, "condition")
                part = {k: v[i : i + chunk].to(self.device) for k, v in flat.items()}
                parts.append(self.conditioner.latent(part, rng))
            self._cond_latents[split] = torch.cat(parts).view(S, G, -1)
        return self._cond_latents[split]

    def condition_and_source(
        self,
        batch: dict[str, torch.Tensor],
        n: int,
        split: str | None = None,
        rng: Random | None = None,
    ) -> tuple[Condition | None, torch.Tensor]:
        """The condition and ``n`` source samples ``(n, D)`` in normalised latent units, from
        one encoding of the grasp: a conditioner with a VAE latent ``mu_c`` (for the stored
        grasps of ``split``, computed once per grasp by :meth:`_grasp_latents`; for a batch of
        no split, computed here) projects it to the condition, and the warm source is centred
        on it, so condition and source see the same encoding, in training as in sampling."""
        if split == "train" and self.touches > 1:
            batch = self.touch_batch(batch)
        if not self.has_latent_condition:
            return super().condition_and_source(batch, n, split, rng)
        if split is not None and "grasp" in batch:
            mu_c = self._grasp_latents(split)[batch["index"], batch["grasp"]]
        else:
            mu_c = self.conditioner.latent(batch, rng)
        cond = self.conditioner.project(mu_c)
        noise = self.noise(n, rng)
        if self.source == "gaussian":
            return cond, noise
        return cond, self.normalize(mu_c) + self.warm_sigma * noise

    def on_fit_start(self) -> None:
        super().on_fit_start()
        if self.candidate_touches:
            self.training_touches()  # made (or read from the cache) before the first step

    def training_touches(self) -> dict[str, np.ndarray]:
        """The training split's touch slots ``(S, G + T, ...)``: its ``G`` stored grasps, then
        ``candidate_touches`` candidate touches (:func:`~zoo.systems.shape_from_grasp.touch_data.
        candidate_touches`), of the :data:`TOUCH_KEYS` the conditioner reads and
        ``grasp_mask``; made once."""
        if self._touch_arrays is None:
            keys = ("grasp_mask", *(k for k in TOUCH_KEYS if k in self.conditioner.batch_keys))
            arrays = self.shape_data.split_arrays("train", keys)
            if self.candidate_touches:
                from zoo.systems.shape_from_grasp.touch_data import MESH_KEYS, candidate_touches

                try:
                    meshes = self.shape_data.split_arrays("train", MESH_KEYS)
                except KeyError as exc:
                    raise RecipeError(
                        f"task.candidate_touches executes touches on the training meshes; "
                        f"this data has none ({exc}): set task.candidate_touches=0"
                    ) from exc
                contacts = arrays["contacts"]
                free = arrays["free_points"].shape[2] if "free_points" in arrays else 0
                touched = candidate_touches(meshes, self.candidate_touches, contacts.shape[2], free)
                arrays = {k: np.concatenate([v, touched[k]], axis=1) for k, v in arrays.items()}
            self._touch_arrays = arrays
        return self._touch_arrays

    def touch_batch(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """A training batch whose grasps are replaced by touch sets of up to ``touches`` grasps
        of each item's shape (:func:`~zoo.systems.shape_from_grasp.touches.draw_touches`; the item's
        own grasp first, or with ``candidate_touches`` any of its slots; drawn from torch's
        global generator, which training seeds step by step). ``grasp`` is dropped: the
        condition is no longer one stored grasp's."""
        arrays = self.training_touches()
        index = batch["index"].cpu()
        valid = torch.from_numpy(arrays["grasp_mask"][index.numpy()])
        first = batch["grasp"].cpu()
        if self.candidate_touches:
            first = torch.multinomial(valid.float(), 1).squeeze(1)
        grasps, chosen = draw_touches(valid, first, self.touches, None)
        union = union_of_touches(gather_touches(arrays, index, grasps), chosen)
        out = {k: v for k, v in batch.items() if k != "grasp"}
        out.update({k: v.to(self.device) for k, v in union.items()})
        return out

    def refine(self, z: torch.Tensor, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Latents ``z (B, D)`` refined to agree with ``batch``'s touches (contacts, and free
        space where the batch has it) by ``refine_steps`` steps (:mod:`.refine`)."""
        points, solid, mask = touch_constraints(batch, self.refine_offset)
        with torch.inference_mode(False):  # the points' part of the decoder, once for all steps
            features = self.vae.point_features(points.to(z).clone())
        return refine_latents(
            lambda latents, _: self.vae.decode_features(features, latents), z, points.to(z),
            solid, mask, self.refine_steps, self.refine_lr, self.refine_prior,
            self.latent_std.view(-1),
        )  # fmt: skip

    @property
    def refined_row(self) -> str:
        """The evaluation row of the refined estimates."""
        return f"{self.row_name}_refined"

    # -- validation -------------------------------------------------------------------------------

    @property
    def reports_val_iou(self) -> bool:
        """Whether validation decodes estimates for ``val/iou`` (a conditional model with
        ``iou_shapes > 0``)."""
        return self.conditional and self.iou_shapes > 0

    def on_validation_epoch_start(self) -> None:
        self.val_iou.reset()

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        """The validation loss, and the IoU of the estimates of the first ``iou_shapes`` val
        shapes (by index: the same shapes whatever the number of processes)."""
        super().validation_step(batch, batch_idx)
        keep = batch["index"] < self.iou_shapes
        if self.reports_val_iou and keep.any():
            sub = {k: v[keep] for k, v in batch.items()}
            z = self.generate(sub, split="val")
            self.val_iou.update(decode_grid(self.vae, z, sub["grid"].shape[-1]), sub["grid"])

    def on_validation_epoch_end(self) -> None:
        if self.reports_val_iou:  # every process computes it: a synchronised metric
            self.log("val/iou", self.val_iou.compute())

    # -- evaluation -------------------------------------------------------------------------------

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        return ShapeRowMetrics(self.chamfer_points, shapes=self.conditional)

    def eval_rows(self) -> list[str]:
        """The model's and the compared rows, then the baselines: the VAE's reconstruction, a
        random training latent and (conditional models) the nearest training shape."""
        rows = super().eval_rows()
        if self.refine_steps > 0 and self.conditional:
            rows.insert(1, self.refined_row)
        if self.baselines:
            rows += ["vae_recon", "random_latent"]
            if self.conditional:
                rows.append("nearest_shape")
        return rows

    def variant_rows(self) -> list[str]:
        """The refined samples' row, when refining."""
        return [self.refined_row] if self.refine_steps > 0 and self.conditional else []

    def on_test_epoch_start(self) -> None:
        super().on_test_epoch_start()
        if self.conditional and self.baselines:
            surfaces = self.shape_data.split_arrays("train", ("surface",))["surface"]
            self._retrieval = ContactRetrieval(surfaces)
        self._random = torch.randperm(
            len(self.split_latents("train")), generator=torch.Generator().manual_seed(0)
        ).to(self.device)
        self._figures = ShapeEstimateFigures()

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        if self.eval_shapes is not None:
            keep = batch["index"] < self.eval_shapes  # the first eval_shapes shapes of the split
            if not keep.any():
                return
            batch = {k: v[keep] for k, v in batch.items()}
        real = self.target_latents(batch, split)
        latents = {self.row_name: self.generate(batch, split=split)}
        if self.refine_steps > 0 and self.conditional:
            latents[self.refined_row] = self.refine(latents[self.row_name], batch)
        for other in self.compared.values():
            latents[other.row_name] = other.generate(batch, split=split)
        train_latents = self.split_latents("train")
        if self.baselines:
            latents["vae_recon"] = real
            latents["random_latent"] = train_latents[
                self._random[batch["index"] % len(self._random)]
            ]
        if not self.conditional:  # generated latents against the real ones: Table II
            for row, z in latents.items():
                self.metric_row(split, row).update(None, None, None, z, real)
            return
        surface_seeds = self.item_random(batch, split, "surface").seeds
        R = batch["grid"].shape[-1]
        grids = {row: decode_grid(self.vae, z, R) for row, z in latents.items()}
        if self.baselines:
            nearest = self._retrieval.query(
                batch["contacts"].cpu().numpy(), batch["contact_mask"].cpu().numpy()
            )
            grids["nearest_shape"] = torch.from_numpy(
                self.shape_data.shape_grids("train", nearest)
            ).to(self.device, torch.float32)
            latents["nearest_shape"] = train_latents[torch.from_numpy(nearest).to(self.device)]
        for row, probs in grids.items():
            self.metric_row(split, row).update(
                probs, batch["grid"], batch["surface"], latents[row], real, surface_seeds,
                batch["index"],
            )  # fmt: skip
        if split == self.shape_data.eval_splits[0]:
            self._collect_figures(batch, grids, split)

    def differenced_rows(self) -> list[str]:
        """The rows the model is compared with shape by shape: each compared stage and the
        retrieval baseline (``nearest_shape``)."""
        rows = [other.row_name for other in self.compared.values()]
        if self.refine_steps > 0 and self.conditional:
            rows.insert(0, self.refined_row)
        return rows + (["nearest_shape"] if self.conditional and self.baselines else [])

    def _log_differences(self) -> None:
        """``<split>_difference/model_vs_<row>/<metric>``: the model minus each of
        :meth:`differenced_rows` on IoU, extDF and RayV, with paired bootstrap intervals over
        the split's evaluated shapes."""
        if not self.conditional:
            return
        for split, rows in self.rows.items():
            for name in PAIRED:
                mine = rows[self.row_name].per_shape(name)
                for other in self.differenced_rows():
                    self.log_paired_difference(
                        split, other, name, mine, rows[other].per_shape(name)
                    )

    def _collect_figures(
        self, batch: dict[str, torch.Tensor], grids: dict[str, torch.Tensor], split: str
    ) -> None:
        """Keep the shapes of ``split`` (the first evaluated) of index below ``pictures``
        (whichever process sees them) with their estimates, and with ``probability_samples``
        the mean of that many samples."""
        R = batch["grid"].shape[-1]
        for i in torch.nonzero(batch["index"] < self.pictures).flatten().tolist():
            estimates = {k: v[i] for k, v in grids.items()}
            if self.probability_samples > 0:  # the paper's Fig. 5: mean over sampled shapes
                k = self.probability_samples
                one = {key: v[i : i + 1].expand(k, *v.shape[1:]) for key, v in batch.items()}
                z = self.generate(one, split=split, draw=torch.arange(1, k + 1))
                estimates[f"mean of {k}"] = decode_grid(self.vae, z, R).mean(0)
            self._figures.add(batch, i, estimates, split)

    def on_test_epoch_end(self) -> None:
        super().on_test_epoch_end()
        self._log_differences()

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """The shape estimates of the first :attr:`pictures` shapes of the first evaluated split
        (test), gathered by the evaluation (:meth:`test_step`)."""
        return {"shape_estimates": self._figures.write(folder)} if self._figures.figures else {}
