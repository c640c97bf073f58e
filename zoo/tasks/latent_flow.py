"""Conditional latent flow matching (``task/latent_flow``): shapes from grasps, the seed's Sec. III-D.

A frozen occupancy VAE (from the required ``vae`` stage) maps shapes to latents; a denoiser
learns, under an objective, to generate those latents from a grasp's condition; decoding a
generated latent on a grid gives the shape estimate. The evaluation puts the model beside the
VAE's own reconstruction (the ceiling), a random training latent (knows nothing of the grasp)
and the training shape whose surface lies closest to the grasp's contacts (retrieval).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from scipy.spatial import cKDTree
from torchmetrics import MeanMetric

from zoo.errors import RecipeError
from zoo.models.conditioners import Conditioner
from zoo.models.denoisers import Denoiser
from zoo.models.objectives import Objective
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes
from zoo.registry import TASKS
from zoo.tasks.base import Task
from zoo.tasks.shape_metrics import HIGHER_IS_BETTER, ShapeRowMetrics

log = logging.getLogger("zoo")


class ContactRetrieval:
    """The nearest training shape by contact fit: the shape whose surface samples lie closest,
    on average, to a grasp's contacts."""

    def __init__(self, surfaces: np.ndarray) -> None:
        self.trees = [cKDTree(s) for s in surfaces]

    def query(self, contacts: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Indices ``(B,)`` of the best-fitting training shapes for ``contacts (B, K, 3)``."""
        B, K, _ = contacts.shape
        flat = contacts.reshape(-1, 3)
        weights = mask.reshape(B, K).astype(np.float64)
        weights /= np.maximum(weights.sum(1, keepdims=True), 1)
        scores = np.stack(
            [(tree.query(flat)[0].reshape(B, K) * weights).sum(1) for tree in self.trees], axis=1
        )
        return scores.argmin(axis=1)


@TASKS.register("latent_flow")
class LatentFlowTask(Task):
    """Generate VAE latents from grasp conditions; estimate shapes by decoding them.

    Args:
        vae: the VAE's architecture (link it: ``${requires.vae.task.vae}``); its weights come
            from the required ``vae`` stage and stay frozen.
        denoiser: the denoiser node; ``dim`` must equal the VAE's latent size and ``cond_dim``
            the conditioner's output size.
        objective: the objective node (``flow_matching``, ``ddpm``, ``edm`` or ``regression``).
        conditioner: the grasp encoder node (``null``: unconditional generation, the seed's
            Table II; evaluation then reports the generative metrics only).
        source: ``gaussian`` (standard normal source) or ``warm`` (source mean = the
            conditioner's VAE encoding of the contacts, the seed's warm init).
        warm_sigma: standard deviation around the warm-init mean (in normalised latent units).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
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
            occupancy is pictured beside the estimates (the seed's Fig. 5; 0: none).

    Latents are standardised per dimension with the training set's mean and standard
    deviation (saved with the model), so that one source scale suits every VAE.
    """

    stage = "flow"
    summary_keys = ("train/loss", "val/loss", "val/iou")
    higher_is_better = HIGHER_IS_BETTER

    def __init__(
        self,
        vae: OccupancyVAE,
        denoiser: Denoiser,
        objective: Objective,
        conditioner: Conditioner | None,
        source: Literal["gaussian", "warm"] = "gaussian",
        warm_sigma: float = 1.0,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        sample_steps: int = 10,
        iou_shapes: int = 32,
        chamfer_points: int = 2048,
        compare_with: list[str] | None = None,
        pictures: int = 4,
        eval_shapes: int | None = None,
        batch_size: int | None = None,
        baselines: bool = True,
        probability_samples: int = 24,
    ) -> None:
        super().__init__()
        self.vae = vae.requires_grad_(False).eval()
        self.denoiser = denoiser
        self.objective = objective
        self.conditioner = conditioner
        self.source = source
        self.warm_sigma = warm_sigma
        self.lr = lr
        self.weight_decay = weight_decay
        if sample_steps < 1:
            raise RecipeError(f"task.sample_steps must be at least 1, got {sample_steps}")
        self.sample_steps = sample_steps
        self.iou_shapes = iou_shapes
        self.chamfer_points = chamfer_points
        self.compare_with = list(compare_with or [])
        self.pictures = pictures
        self.eval_shapes = eval_shapes
        self.batch_size = batch_size
        self.baselines = baselines
        self.probability_samples = probability_samples
        self._check_links()
        if conditioner is not None:
            conditioner.bind_vae(self.vae)
        if source == "warm" and (conditioner is None or not conditioner.has_latent):
            raise ValueError(
                "source: warm needs a conditioner with a VAE latent (e.g. vae_contacts)"
            )
        self.register_buffer("latent_mean", torch.zeros(vae.latent_dim))
        self.register_buffer("latent_std", torch.ones(vae.latent_dim))
        self.compared: dict[str, LatentFlowTask] = {}
        self._latents: dict[str, torch.Tensor] = {}
        self._cond_latents: dict[str, torch.Tensor] = {}
        self._val_loss = MeanMetric()

    @property
    def row_name(self) -> str:
        """This model's row in the evaluation table: ``<objective>_<source>`` (``flow_warm``,
        ``ddpm_gaussian``, ...), or the objective's name alone when it ignores the source."""
        label = self.objective.row_label
        return label if self.objective.deterministic else f"{label}_{self.source}"

    @property
    def conditional(self) -> bool:
        return self.conditioner is not None

    def condition(self, batch: dict[str, torch.Tensor]) -> torch.Tensor | None:
        """The conditioner's output ``(B, C)``, or ``None`` for an unconditional model."""
        return None if self.conditioner is None else self.conditioner(batch)

    def _check_links(self) -> None:
        problems = []
        if self.denoiser.dim != self.vae.latent_dim:
            problems.append(
                f"task.denoiser.dim={self.denoiser.dim} but the VAE's latent_dim={self.vae.latent_dim}"
            )
        cond_features = 0 if self.conditioner is None else self.conditioner.out_features
        if self.denoiser.cond_dim != cond_features:
            problems.append(
                f"task.denoiser.cond_dim={self.denoiser.cond_dim} but the conditioner gives {cond_features}"
                + (" (no conditioner: set cond_dim: 0)" if self.conditioner is None else "")
            )
        if problems:
            raise ValueError(
                "; ".join(problems) + " (link them: dim: ${requires.vae.task.vae.latent_dim})"
            )

    def check_requirements(self, stages: set[str]) -> None:
        if "vae" not in stages:
            raise RecipeError("task/latent_flow needs `requires: {vae: <vae recipe>}`")
        missing = [s for s in self.compare_with if s not in stages]
        if missing:
            raise RecipeError(f"task.compare_with names {missing}, which are not under requires:")

    # -- stages ----------------------------------------------------------------------------------

    def use_requirements(self, checkpoints: Mapping[str, Path]) -> None:
        from zoo.checkpoint import load, read_checkpoint

        super().use_requirements(checkpoints)
        state = read_checkpoint(checkpoints["vae"])["state_dict"]
        self.vae.load_state_dict(
            {k[len("vae.") :]: v for k, v in state.items() if k.startswith("vae.")}
        )
        for stage in self.compare_with:
            other = load(checkpoints[stage])
            if not isinstance(other, LatentFlowTask):
                raise RecipeError(f"task.compare_with: {stage!r} is not a latent_flow stage")
            self.compared[stage] = other

    # -- latents ----------------------------------------------------------------------------------

    def normalize(self, z: torch.Tensor) -> torch.Tensor:
        return (z - self.latent_mean) / self.latent_std

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.latent_std + self.latent_mean

    def _split_latents(self, split: str) -> torch.Tensor:
        if split not in self._latents:
            arrays = self.trainer.datamodule.splits[split].arrays
            self._latents[split] = encode_shapes(
                self.vae, arrays["points"], arrays["occ"], self.device
            )
        return self._latents[split]

    def on_fit_start(self) -> None:
        train = self._split_latents("train")
        self.latent_mean.copy_(train.mean(0))
        self.latent_std.copy_(train.std(0).clamp(min=1e-4))

    def condition_and_source(
        self, batch: dict[str, torch.Tensor], n: int, mu_c: torch.Tensor | None = None
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        """The condition ``(n, C)`` (``None`` unconditional) and source samples ``(n, D)`` in
        normalised latent units, from one encoding of the grasp: a conditioner with a VAE latent
        ``mu_c`` (given, or computed here) projects it to the condition, and the warm source is
        centred on it, so condition and source see the same encoding, in training as here."""
        if self.conditioner is not None and self.conditioner.has_latent:
            mu_c = self.conditioner.latent(batch) if mu_c is None else mu_c
            cond = self.conditioner.project(mu_c)
        else:
            cond = self.condition(batch)
        noise = torch.randn(n, self.vae.latent_dim, device=self.device)
        if self.source == "gaussian":
            return cond, noise
        return cond, self.normalize(mu_c) + self.warm_sigma * noise

    @torch.no_grad()
    def estimate(self, batch: dict[str, torch.Tensor], steps: int | None = None) -> torch.Tensor:
        """Generated latents ``(B, D)`` (in the VAE's units) for a grasp batch (unconditional:
        one sample per item of the batch)."""
        cond, x0 = self.condition_and_source(batch, len(next(iter(batch.values()))))
        x = self.objective.sample(self.denoiser, cond, steps or self.sample_steps, x0=x0)
        return self.denormalize(x)

    # -- training ---------------------------------------------------------------------------------

    @torch.no_grad()
    def _grasp_latents(self, split: str, chunk: int = 512) -> torch.Tensor | None:
        """The conditioner's latent of every grasp of a split, ``(S, G, D)``, computed once
        (``None`` for a conditioner without one)."""
        if self.conditioner is None or not self.conditioner.has_latent:
            return None
        if split not in self._cond_latents:
            a = self.trainer.datamodule.splits[split].arrays
            S, G = a["grasp_mask"].shape
            flat = {
                k: torch.from_numpy(a[k].reshape(S * G, *a[k].shape[2:]))
                for k in self.conditioner.batch_keys
            }
            parts = [
                self.conditioner.latent(
                    {k: v[i : i + chunk].to(self.device) for k, v in flat.items()}
                )
                for i in range(0, S * G, chunk)
            ]
            self._cond_latents[split] = torch.cat(parts).view(S, G, -1)
        return self._cond_latents[split]

    def _loss(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        x1 = self.normalize(self._split_latents(split)[batch["index"]])
        latents = self._grasp_latents(split) if "grasp" in batch else None
        mu_c = None if latents is None else latents[batch["index"], batch["grasp"]]
        cond, x0 = self.condition_and_source(batch, len(x1), mu_c)
        return self.objective.loss(self.denoiser, x1, cond, x0=x0)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss = self._loss(batch, "train")
        self.log("train/loss", loss, on_epoch=True, prog_bar=True, batch_size=len(batch["index"]))
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        params = [p for p in self.parameters() if p.requires_grad]
        fused = {"fused": True} if all(p.device.type in ("cpu", "cuda") for p in params) else {}
        return torch.optim.AdamW(params, lr=self.lr, weight_decay=self.weight_decay, **fused)

    def on_validation_epoch_start(self) -> None:
        self._val_seen = 0
        self._val_iou = ShapeRowMetrics().shape["iou"].to(self.device)

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        B = len(batch["index"])
        self._val_loss.update(self._loss(batch, "val"), B)  # reduced over processes by its state
        self.log("val/loss", self._val_loss, on_epoch=True, batch_size=B)
        n = min(B, self.iou_shapes - self._val_seen) if self.conditional else 0
        if n > 0:
            sub = {k: v[:n] for k, v in batch.items()}
            probs = decode_grid(self.vae, self.estimate(sub), sub["grid"].shape[-1])
            self._val_iou.update(probs, sub["grid"])
            self._val_seen += n

    def on_validation_epoch_end(self) -> None:
        if self._val_seen:
            self.log("val/iou", self._val_iou.compute())

    # -- evaluation -------------------------------------------------------------------------------

    def on_test_epoch_start(self) -> None:
        dm = self.trainer.datamodule
        self._rows: dict[tuple[str, str], ShapeRowMetrics] = {}
        if self.conditional and self.baselines:
            self._retrieval = ContactRetrieval(dm.splits["train"].arrays["surface"])
        self._train_grids = dm.splits["train"]
        self._random = torch.randperm(
            len(self._split_latents("train")), generator=torch.Generator().manual_seed(0)
        )
        self._figures: list[dict[str, Any]] = []
        for other in self.compared.values():
            other.to(self.device)

    def _row(self, split: str, row: str) -> ShapeRowMetrics:
        if (split, row) not in self._rows:
            self._rows[(split, row)] = ShapeRowMetrics(self.chamfer_points)
        return self._rows[(split, row)]

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.trainer.datamodule.eval_splits[dataloader_idx]
        if self.eval_shapes is not None:
            keep = batch["index"] < self.eval_shapes  # the first eval_shapes shapes of the split
            if not keep.any():
                return
            batch = {k: v[keep] for k, v in batch.items()}
        real = self._split_latents(split)[batch["index"]]
        latents = {self.row_name: self.estimate(batch)}
        for other in self.compared.values():
            latents[other.row_name] = other.estimate(batch)
        train_latents = self._split_latents("train")
        if self.baselines:
            latents["vae_recon"] = real
            latents["random_latent"] = train_latents[
                self._random[batch["index"] % len(self._random)]
            ]
        if not self.conditional:  # generated latents against the real ones: Table II
            for row, z in latents.items():
                self._row(split, row).update(None, None, None, z, real)
            return
        R = batch["grid"].shape[-1]
        grids = {row: decode_grid(self.vae, z, R) for row, z in latents.items()}
        if self.baselines:
            nearest = self._retrieval.query(
                batch["contacts"].cpu().numpy(), batch["contact_mask"].cpu().numpy()
            )
            grids["nearest_shape"] = torch.stack(
                [torch.from_numpy(self._train_grids.grid(int(i))) for i in nearest]
            ).to(self.device, torch.float32)
            latents["nearest_shape"] = train_latents[torch.from_numpy(nearest).to(self.device)]
        for row, probs in grids.items():
            self._row(split, row).update(probs, batch["grid"], batch["surface"], latents[row], real)
        if split == "val" and len(self._figures) < self.pictures:
            self._collect_figures(batch, grids)

    def _collect_figures(
        self, batch: dict[str, torch.Tensor], grids: dict[str, torch.Tensor]
    ) -> None:
        R = batch["grid"].shape[-1]
        for i in range(min(len(batch["index"]), self.pictures - len(self._figures))):
            estimates = {k: v[i].cpu().numpy() for k, v in grids.items()}
            if self.probability_samples > 0:  # the seed's Fig. 5: mean over sampled shapes
                one = {
                    k: v[i : i + 1].expand(self.probability_samples, *v.shape[1:])
                    for k, v in batch.items()
                }
                mean = decode_grid(self.vae, self.estimate(one), R).mean(0)
                estimates[f"mean of {self.probability_samples}"] = mean.cpu().numpy()
            mask = batch["contact_mask"][i]
            self._figures.append(
                {
                    "index": int(batch["index"][i]),
                    "truth": batch["grid"][i].float().cpu().numpy(),
                    "estimates": estimates,
                    "contacts": batch["contacts"][i][mask].cpu().numpy(),
                    "normals": batch["normals"][i][mask].cpu().numpy(),
                }
            )

    def on_test_epoch_end(self) -> None:
        for (split, row), metrics in self._rows.items():
            for name, value in metrics.compute().items():
                self.log(f"{split}/{row}/{name}", value, add_dataloader_idx=False)
        self._write_pictures()

    def _write_pictures(self) -> None:
        if not self._figures or not self.trainer.default_root_dir:
            return
        from zoo.viz.shape_estimates import plot_shape_estimates

        folder = Path(self.trainer.default_root_dir) / "pictures"
        paths = [
            plot_shape_estimates(
                f["truth"],
                f["estimates"],
                f["contacts"],
                f["normals"],
                folder / f"val_{f['index']:04d}.png",
                title=f"val shape {f['index']}",
            )
            for f in self._figures
        ]
        log_image = getattr(self.logger, "log_image", None)
        if log_image is not None:
            log_image(key="shape_estimates", images=[str(p) for p in paths])
