"""The world model's rollout table: PSNR and SSIM per horizon step (torchmetrics), and how far a
rollout moves when its actions change.

A row holds, for each step ``h = 1 .. H`` of the rollouts, the PSNR of every image
(torchmetrics' ``peak_signal_noise_ratio``, ``data_range=1``, capped at :data:`MAX_PSNR` so that
an exact copy, a static stretch of video under ``copy_last``, does not make the mean infinite),
averaged over images, and a :class:`~torchmetrics.image.StructuralSimilarityIndexMeasure`
(``data_range=1``), and, for the rows whose actions were zeroed or shuffled, the mean absolute
pixel difference from the model's own rollout (``moved``, in [0, 1] units).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import nn
from torchmetrics import MeanMetric
from torchmetrics.functional.image import peak_signal_noise_ratio
from torchmetrics.image import StructuralSimilarityIndexMeasure

from zoo.metrics.vector_sets import VectorSetMetric

HIGHER_IS_BETTER = {
    "psnr": True,
    "ssim": True,
    "moved": None,  # a measure of action sensitivity: neither way is better in itself
}


def reported_steps(report_steps: Sequence[int], horizon: int) -> list[int]:
    """The steps a table of ``horizon``-step rollouts reports: ``report_steps`` within 1 to
    ``horizon``, and the last step, in order."""
    return sorted({int(h) for h in report_steps if 1 <= h <= horizon} | {horizon})


def higher_is_better(report_steps: Sequence[int]) -> dict[str, bool | None]:
    """:data:`HIGHER_IS_BETTER` with the per-step columns of ``report_steps``."""
    steps = {f"{m}_{h}": True for h in report_steps for m in ("psnr", "ssim")}
    return {**HIGHER_IS_BETTER, **steps}


#: the PSNR of an image equal to its target (dB): a mean squared error of 1e-10
MAX_PSNR = 100.0


def image_psnr(preds: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """PSNR ``(B,)`` of each image of ``preds (B, C, H, W)`` against ``target``, both in [0, 1],
    capped at :data:`MAX_PSNR`."""
    psnr = peak_signal_noise_ratio(preds, target, data_range=1.0, reduction="none", dim=(1, 2, 3))
    return psnr.clamp(max=MAX_PSNR)


class ImagePSNR(MeanMetric):
    """The mean over images of :func:`image_psnr`: ``update(preds (B, C, H, W), target)``."""

    higher_is_better = True

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:  # type: ignore[override]
        super().update(image_psnr(preds, target))


class RolloutPSNR(VectorSetMetric):
    """Each rollout's PSNR averaged over its steps, kept by rollout so that two rows' rollouts
    can be paired: ``update(psnr (B, H), index (B,))``, :meth:`per_item` ``(N,)`` ordered by
    ``index`` (every process's, after a sync)."""

    higher_is_better = True

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.add_set_state("rows")

    def update(self, psnr: torch.Tensor, index: torch.Tensor) -> None:  # type: ignore[override]
        rows = torch.stack([index.to(psnr.device).double(), psnr.double().mean(dim=1)], dim=1)
        self.append_set("rows", rows)

    def per_item(self) -> torch.Tensor:
        rows = self.gathered_set("rows")
        if rows.numel() == 0:
            return torch.zeros(0, dtype=torch.float64, device=self.device)
        return rows[torch.argsort(rows[:, 0]), 1]

    def compute(self) -> torch.Tensor:
        return self.per_item().mean()


class RolloutMetrics(nn.Module):
    """One row of the rollout table (module docstring).

    Args:
        horizon: ``H``, steps of the rollouts.
        moved: whether the row also measures the distance from a reference rollout.
        report_steps: steps (from 1) reported besides the means; the last is always reported.

    ``update(preds (B, H, C, H', W'), future (B, H, C, H', W'), reference=None, index=None)``,
    all in [0, 1]; ``reference``: the rollout ``moved`` is measured from; ``index (B,)``: the
    rollouts' keys in their split. ``compute()`` gives ``psnr`` and ``ssim`` averaged over the
    steps and at each reported step ``h`` (``psnr_<h>``, ``ssim_<h>``), and ``moved``;
    :meth:`per_step` every step; :attr:`items` each rollout's PSNR (:class:`RolloutPSNR`), for
    paired differences between rows.
    """

    def __init__(
        self, horizon: int, moved: bool = False, report_steps: Sequence[int] = (1,)
    ) -> None:
        super().__init__()
        self.horizon = horizon
        self.report_steps = reported_steps(report_steps, horizon)
        self.psnr = nn.ModuleList(MeanMetric() for _ in range(horizon))  # of image_psnr
        self.ssim = nn.ModuleList(
            StructuralSimilarityIndexMeasure(data_range=1.0) for _ in range(horizon)
        )
        self.moved = MeanMetric() if moved else None
        self.items = RolloutPSNR()

    def update(
        self,
        preds: torch.Tensor,
        future: torch.Tensor,
        reference: torch.Tensor | None = None,
        index: torch.Tensor | None = None,
    ) -> None:
        if preds.shape != future.shape or preds.shape[1] != self.horizon:
            raise ValueError(
                f"rollouts {tuple(preds.shape)} and futures {tuple(future.shape)} must be equal "
                f"(B, {self.horizon}, C, H, W)"
            )
        preds, future = preds.float(), future.float()
        psnr = []
        for h in range(self.horizon):
            psnr.append(image_psnr(preds[:, h], future[:, h]))
            self.psnr[h].update(psnr[-1])
            self.ssim[h].update(preds[:, h], future[:, h])
        index = torch.arange(len(preds)) if index is None else index
        self.items.update(torch.stack(psnr, dim=1), index)
        if self.moved is not None:
            if reference is None:
                raise ValueError("this row measures `moved`: give the model's rollout")
            distance = (preds - reference.float()).abs().flatten(1).mean(1)
            self.moved.update(distance, weight=torch.ones_like(distance))

    def per_step(self) -> dict[str, list[float]]:
        """``{"psnr": [H values], "ssim": [H values]}``."""
        return {
            "psnr": [float(m.compute()) for m in self.psnr],
            "ssim": [float(m.compute()) for m in self.ssim],
        }

    def compute(self) -> dict[str, torch.Tensor]:
        psnr = torch.stack([m.compute() for m in self.psnr])
        ssim = torch.stack([m.compute() for m in self.ssim])
        values = {"psnr": psnr.mean(), "ssim": ssim.mean()}
        for h in self.report_steps:
            values[f"psnr_{h}"], values[f"ssim_{h}"] = psnr[h - 1], ssim[h - 1]
        if self.moved is not None:
            values["moved"] = self.moved.compute()
        return values

    def reset(self) -> None:
        for metric in [*self.psnr, *self.ssim, self.items, *filter(None, [self.moved])]:
            metric.reset()
