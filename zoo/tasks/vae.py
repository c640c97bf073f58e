"""The occupancy-VAE stage (``task/vae``): BCE + KL with a linear ramp, IoU against baselines."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from zoo.errors import RecipeError
from zoo.metrics import OccupancyIoU
from zoo.models.vae import OccupancyVAE, decode_grid, encode_shapes
from zoo.registry import TASKS
from zoo.tasks.base import Task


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
    """Train an occupancy VAE on labelled query points (the seed's Sec. III-B).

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
        kl_weight: final weight of the KL term.
        kl_ramp_steps: steps of the linear ramp of the KL weight (0: no ramp).
        encode_points: query points encoded per shape and step (``null``: all).
        decode_points: query points decoded per shape and step (``null``: the encoded ones, or
            with ``cross_view`` all the others).
        cross_view: decode points other than the encoded ones.
        iou_shapes: val shapes whose grids are decoded at each validation (the final test
            decodes all of them).
    """

    stage = "vae"
    summary_keys = (
        "train/bce",
        "train/kl",
        "val/bce",
        "val/kl",
        "val/iou",
        "val/iou_random_latent",
    )

    def __init__(
        self,
        vae: OccupancyVAE,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        kl_weight: float = 1e-3,
        kl_ramp_steps: int = 1000,
        encode_points: int | None = None,
        decode_points: int | None = None,
        cross_view: bool = False,
        iou_shapes: int = 64,
    ) -> None:
        super().__init__()
        if not cross_view and decode_points not in (None, encode_points):
            raise ValueError(
                "without cross_view the decoded points are the encoded ones: leave decode_points unset"
            )
        self.vae = vae
        self.lr = lr
        self.weight_decay = weight_decay
        self.kl_weight = kl_weight
        self.kl_ramp_steps = kl_ramp_steps
        self.encode_points = encode_points
        self.decode_points = decode_points
        self.cross_view = cross_view
        self.iou_shapes = iou_shapes
        self.iou = nn.ModuleDict()
        self._random_latents: torch.Tensor | None = None
        self._iou_seen = 0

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
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """BCE ``()``, KL ``()`` and the posterior mean ``(B, D)``."""
        mu, logvar = self.vae.encode(enc_pts, enc_occ)
        z = self.vae.sample_posterior(mu, logvar) if sample else mu
        logits = self.vae.decode(dec_pts, z)
        bce = F.binary_cross_entropy_with_logits(logits, dec_occ.float())
        kl = self.vae.kl(mu, logvar).mean()
        return bce, kl, mu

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
        bce, kl, _ = self.losses(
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

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.lr, weight_decay=self.weight_decay)

    # -- evaluation -------------------------------------------------------------------------------

    def _log_iou(self, key: str, preds: torch.Tensor, target: torch.Tensor) -> None:
        """Update the OccupancyIoU logged as ``key`` (created on first use) with grids."""
        name = key.replace("/", "_")
        if name not in self.iou:
            self.iou[name] = OccupancyIoU().to(self.device)
        self.iou[name].update(preds, target)
        self.log(
            key,
            self.iou[name],
            on_epoch=True,
            batch_size=len(target),
            add_dataloader_idx=False,
            metric_attribute=f"iou.{name}",
        )

    @torch.no_grad()
    def _encode_random_training_shapes(self, n: int) -> torch.Tensor:
        """Posterior means ``(n, D)`` of ``n`` training shapes chosen with a fixed seed."""
        arrays = self.trainer.datamodule.splits["train"].arrays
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
        bce, kl, mu = self.losses(points, occ, points, occ, sample=False)
        self.log_dict(
            {f"{split}/bce": bce, f"{split}/kl": kl, f"{split}/loss": bce + self.kl_weight * kl},
            on_epoch=True,
            batch_size=B,
            add_dataloader_idx=False,
        )
        n = B if limit is None else max(0, min(B, limit - self._iou_seen))
        if n == 0 or "grid" not in batch:
            return
        self._iou_seen += n
        target = batch["grid"][:n]
        resolution = target.shape[-1]
        self._log_iou(f"{split}/iou", decode_grid(self.vae, mu[:n], resolution), target)
        random_z = self._random_latents[batch["index"][:n] % len(self._random_latents)]
        self._log_iou(
            f"{split}/iou_random_latent", decode_grid(self.vae, random_z, resolution), target
        )

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._evaluate(batch, "val", limit=self.iou_shapes)

    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        self._evaluate(batch, self.trainer.datamodule.eval_splits[dataloader_idx], limit=None)
