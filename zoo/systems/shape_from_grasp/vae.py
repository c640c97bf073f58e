"""The occupancy-VAE stage (``task/vae``): BCE + KL with a linear ramp, IoU against baselines."""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from torchmetrics import MeanMetric, Metric

from zoo.errors import RecipeError
from zoo.metrics import OccupancyEntropy, OccupancyIoU, PosteriorSigmaSpread
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes
from zoo.registry import TASKS
from zoo.systems.shape_from_grasp.shape_data import MEMBERS as SHAPE_DATA_MEMBERS
from zoo.systems.shape_from_grasp.shape_data import READS as SHAPE_DATA_READS
from zoo.systems.shape_from_grasp.shape_data import ShapeData
from zoo.tasks.base import Task, log_eval_metric
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.optimizers import OptimizerSpec
from zoo.tasks.pictures import picture_count


def pick_points(
    n_total: int, sizes: tuple[int, ...], batch: int, device: torch.device
) -> list[torch.Tensor]:
    """Disjoint random index sets per shape: one ``(B, size)`` tensor for each size."""
    order = torch.rand(batch, n_total, device=device).argsort(dim=1)
    out, start = [], 0
    for size in sizes:
        out.append(order[:, start : start + size])
        start += size
    return out


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x[b, idx[b]]`` for ``x`` of shape ``(B, P, ...)`` and ``idx`` of shape ``(B, M)``."""
    return torch.gather(
        x, 1, idx.view(*idx.shape, *([1] * (x.dim() - 2))).expand(-1, -1, *x.shape[2:])
    )


@TASKS.register("vae")
class VAETask(Task):
    """Train an occupancy VAE on labelled query points (the paper's Sec. III-B).

    Loss: mean binary cross-entropy of the decoded occupancy plus ``beta * KL``, where ``beta``
    ramps linearly from 0 to ``kl_weight`` over ``kl_ramp_steps`` steps and KL is summed over
    latent dimensions and averaged over shapes.

    Each step encodes ``encode_points`` random query points of every shape and decodes either the
    same points or, with ``cross_view``, ``decode_points`` other ones. Validation encodes and
    decodes all points, and decodes occupancy grids for the first ``iou_shapes`` val shapes:
    ``val/iou`` (reconstruction, the ceiling of every latent model) beside
    ``val/iou_random_latent`` (each val shape against a random training shape's latent, the
    baseline that knows nothing of the input).

    Args:
        vae: the VAE node.
        lr: Adam learning rate.
        weight_decay: Adam weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``;
            :mod:`zoo.tasks.lr_schedule`).
        warmup_steps: steps of the learning rate's linear warmup.
        kl_weight: final weight of the KL term.
        kl_ramp_steps: steps of the linear ramp of the KL weight (0: no ramp).
        encode_points: query points encoded per shape and step (``null``: all).
        decode_points: query points decoded per shape and step (``null``: the encoded ones, or
            with ``cross_view`` all the others).
        cross_view: decode points other than the encoded ones.
        iou_shapes: val shapes whose grids are decoded at each validation (the final test
            decodes all of them).
        pictures: after the final evaluation, picture the decoded interpolation between the
            first two val shapes in this many steps (the paper's Fig. 3) and a t-SNE of the val
            and held-out latents coloured by family, in the run's ``pictures/`` (and wandb);
            0: none.

    Evaluation metrics per split: ``bce``, ``kl``, ``loss``, ``sigma_spread`` (the paper's
    std(σ/dim), :class:`~zoo.metrics.PosteriorSigmaSpread`), ``entropy`` of the decoded grids
    (:class:`~zoo.metrics.OccupancyEntropy`), ``iou`` and ``iou_random_latent``.
    """

    datamodule_needs = SHAPE_DATA_MEMBERS
    datamodule_reads = SHAPE_DATA_READS

    stage = "vae"
    summary_keys = (
        "train/bce",
        "train/kl",
        "val/bce",
        "val/kl",
        "val/iou",
        "val/iou_random_latent",
    )
    higher_is_better = {
        "bce": False,
        "kl": False,
        "loss": False,
        "sigma_spread": False,
        "entropy": False,
        "iou": True,
        "iou_random_latent": True,
    }

    def __init__(
        self,
        vae: OccupancyVAE,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        kl_weight: float = 1e-3,
        kl_ramp_steps: int = 1000,
        encode_points: int | None = None,
        decode_points: int | None = None,
        cross_view: bool = False,
        iou_shapes: int = 64,
        pictures: int | bool = 7,
    ) -> None:
        super().__init__()
        if not cross_view and decode_points not in (None, encode_points):
            raise ValueError(
                "without cross_view the decoded points are the encoded ones: leave decode_points unset"
            )
        self.set_optimization(lr, weight_decay, lr_schedule, warmup_steps)
        self.vae = vae
        self.kl_weight = kl_weight
        self.kl_ramp_steps = kl_ramp_steps
        self.encode_points = encode_points
        self.decode_points = decode_points
        self.cross_view = cross_view
        self.iou_shapes = iou_shapes
        self.pictures = picture_count(pictures, 7)
        self.eval_metrics = nn.ModuleDict()
        self._random_latents: torch.Tensor | None = None
        self._iou_seen = 0

    @property
    def shape_data(self) -> ShapeData:
        return self.trainer.datamodule

    def check_compatible(self, datamodule) -> None:
        total = getattr(datamodule, "points_per_shape", None)
        if total is None:
            return
        enc = self.encode_points or total
        dec = self.decode_points or (total - enc if self.cross_view else enc)
        need = enc + dec if self.cross_view else enc
        if need > total or (self.cross_view and dec <= 0):
            raise RecipeError(
                f"task.encode_points + task.decode_points = {need} but the data has {total} query "
                "points per shape (data.n_uniform + data.n_surface); lower one or the other"
            )

    # -- training ---------------------------------------------------------------------------------

    def beta(self) -> float:
        """KL weight at the current step."""
        if self.kl_ramp_steps <= 0:
            return self.kl_weight
        return self.kl_weight * min(1.0, self.global_step / self.kl_ramp_steps)

    def losses(
        self, enc_pts, enc_occ, dec_pts, dec_occ, sample: bool
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """BCE ``()``, KL ``()`` and the posterior mean and log-variance ``(B, D)``."""
        mu, logvar = self.vae.encode(enc_pts, enc_occ)
        z = self.vae.sample_posterior(mu, logvar) if sample else mu
        logits = self.vae.decode(dec_pts, z)
        bce = F.binary_cross_entropy_with_logits(logits, dec_occ.float())
        kl = self.vae.kl(mu, logvar).mean()
        return bce, kl, mu, logvar

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        points, occ = batch["points"], batch["occ"]
        B, P = occ.shape
        enc = self.encode_points or P
        if self.cross_view:
            dec = self.decode_points or P - enc
            i_enc, i_dec = pick_points(P, (enc, dec), B, points.device)
        else:
            (i_enc,) = pick_points(P, (enc,), B, points.device)
            i_dec = i_enc
        bce, kl, _, _ = self.losses(
            gather_points(points, i_enc),
            gather_points(occ, i_enc),
            gather_points(points, i_dec),
            gather_points(occ, i_dec),
            sample=True,
        )
        beta = self.beta()
        loss = bce + beta * kl
        self.log_dict(
            {"train/bce": bce, "train/kl": kl, "train/loss": loss},
            on_epoch=True,
            prog_bar=True,
            batch_size=B,
        )
        self.log("train/beta", beta, on_step=True, on_epoch=False, batch_size=B)
        return loss

    def optimizer_specs(self) -> list[OptimizerSpec]:
        """Adam, its weight decay an L2 term in the gradient (not AdamW's decoupled decay)."""
        return [OptimizerSpec("model", list(self.parameters()), self.lr, self.weight_decay,
                              kind="adam")]  # fmt: skip

    # -- evaluation -------------------------------------------------------------------------------

    def _log_metric(self, key: str, metric_type: type[Metric], *args: torch.Tensor | float) -> None:
        log_eval_metric(self, key, metric_type, *args)

    @torch.no_grad()
    def _encode_random_training_shapes(self, n: int) -> torch.Tensor:
        """Posterior means ``(n, D)`` of ``n`` training shapes chosen with a fixed seed."""
        arrays = self.shape_data.split_arrays("train", ("points", "occ"))
        pick = torch.randperm(len(arrays["points"]), generator=torch.Generator().manual_seed(0))[:n]
        pick = pick.numpy()
        return encode_shapes(self.vae, arrays["points"][pick], arrays["occ"][pick], self.device)

    def _start_evaluation(self) -> None:
        self._random_latents = self._encode_random_training_shapes(max(self.iou_shapes, 64))
        self._iou_seen = 0

    def on_validation_epoch_start(self) -> None:
        self._start_evaluation()

    def on_test_epoch_start(self) -> None:
        self._start_evaluation()

    def _evaluate(self, batch: dict[str, torch.Tensor], split: str, limit: int | None) -> None:
        points, occ = batch["points"], batch["occ"]
        B = len(points)
        bce, kl, mu, logvar = self.losses(points, occ, points, occ, sample=False)
        losses = {"bce": bce, "kl": kl, "loss": bce + self.kl_weight * kl}
        for name, value in losses.items():  # means over shapes, weighted by batch size
            self._log_metric(f"{split}/{name}", MeanMetric, value, B)
        self._log_metric(f"{split}/sigma_spread", PosteriorSigmaSpread, logvar)
        n = B if limit is None else max(0, min(B, limit - self._iou_seen))
        if n == 0 or "grid" not in batch:
            return
        self._iou_seen += n
        target = batch["grid"][:n]
        resolution = target.shape[-1]
        probs = decode_grid(self.vae, mu[:n], resolution)
        self._log_metric(f"{split}/iou", OccupancyIoU, probs, target)
        self._log_metric(f"{split}/entropy", OccupancyEntropy, probs)
        random_z = self._random_latents[batch["index"][:n] % len(self._random_latents)]
        self._log_metric(
            f"{split}/iou_random_latent",
            OccupancyIoU,
            decode_grid(self.vae, random_z, resolution),
            target,
        )

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._evaluate(batch, "val", limit=self.iou_shapes)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        self._evaluate(batch, self.shape_data.eval_splits[dataloader_idx], limit=None)

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """The paper's Fig. 3 (decoded interpolation between val shapes 0 and 1) and a t-SNE of
        the val and held-out posterior means coloured by family."""
        from zoo.systems.shape_from_grasp.latent_space import plot_interpolation, plot_tsne, tsne_2d

        data = self.shape_data
        latents, labels = [], []
        for name in data.eval_splits:
            a = data.split_arrays(name, ("points", "occ"))
            latents.append(encode_shapes(self.vae, a["points"], a["occ"], self.device))
            labels += [f"{name}: {family}" for family in data.family_names(name)]
        paths = []
        every = torch.cat(latents)
        if len(every) >= 2:  # the first two val shapes (a held-out one if val has only one)
            ends = every[:2]
            alphas = torch.linspace(0, 1, max(2, self.pictures), device=self.device)
            path_z = (1 - alphas[:, None]) * ends[0] + alphas[:, None] * ends[1]
            resolution = data.shape_grids(data.eval_splits[0], [0]).shape[-1]
            grids = decode_grid(self.vae, path_z, resolution).cpu().numpy()
            paths.append(
                plot_interpolation(
                    list(grids),
                    alphas.tolist(),
                    folder / "latent_interpolation.png",
                    title=f"decoded latent interpolation, {labels[0]} → {labels[1]} (colour: depth)",
                )
            )
        z = every.cpu().numpy()
        if len(z) >= 3:
            paths.append(
                plot_tsne(
                    tsne_2d(z), labels, folder / "latent_tsne.png", title="t-SNE of VAE latents"
                )
            )
        return {"latent_space": paths}
