"""The metrics of one row of the Vision2Touch paper's tables, accumulated over batches: per-property
R² and
MAE (torchmetrics), their means over the properties, and the FID of the code images."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from torchmetrics.image.fid import FrechetInceptionDistance
from torchmetrics.regression import MeanAbsoluteError, R2Score


def property_metric_names(names: Sequence[str]) -> list[str]:
    """The keys of :meth:`PropertyRowMetrics.compute`: ``mean_r2``, ``mean_mae``, ``fid``, then
    ``r2_<p>`` and ``mae_<p>`` per property."""
    return ["mean_r2", "mean_mae", "fid", *(f"r2_{p}" for p in names), *(f"mae_{p}" for p in names)]


def higher_is_better(names: Sequence[str]) -> dict[str, bool]:
    """↑ for R², ↓ for MAE and FID (for tables)."""
    return {k: k.startswith(("r2", "mean_r2")) for k in property_metric_names(names)}


class SharedFeatures(nn.Module):
    """A feature network that FID calls without owning it: the task owns (saves, moves) the
    network once, and every row's FID reads it through this parameter-free view, so that the
    rows add nothing to the task's ``state_dict``."""

    def __init__(self, extractor: nn.Module) -> None:
        super().__init__()
        self._extractor = [extractor]  # a list: not registered as a submodule
        self.num_features = extractor.num_features

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self._extractor[0](images)


class PropertyRowMetrics(nn.Module):
    """R² and MAE of each property (torchmetrics' ``R2Score(multioutput="raw_values")``, the
    coefficient of determination over the split's items, and ``MeanAbsoluteError``), their
    means over the properties, and the Fréchet distance between the features of real and
    estimated code images when a feature extractor is given.

    Args:
        names: the properties, in the order of the values' last axis.
        extractor: the FID's feature network (``None``: no FID; ``fid`` is NaN).
    """

    def __init__(self, names: Sequence[str], extractor: nn.Module | None = None) -> None:
        super().__init__()
        self.names = list(names)
        # R² in float64: 1 - RSS / TSS with TSS = Σy² - (Σy)²/n cancels for properties far
        # from 0 with a small spread, and float32 sums then make it depend on their order (the
        # process count) in the fifth digit
        self.r2 = R2Score(multioutput="raw_values").set_dtype(torch.float64)
        self.mae = MeanAbsoluteError(num_outputs=len(self.names))
        self.fid = None
        if extractor is not None:
            features = SharedFeatures(extractor)
            self.fid = FrechetInceptionDistance(feature=features, reset_real_features=True)
        self.reset()

    def _shape_states(self) -> None:
        """Give every state its shape before any item arrives, so that a process that sees no
        item of a split still synchronises states of the others' shapes: an empty update
        shapes R²'s per-property sums, and FID's output dtype is set (its update sets it)."""
        empty = torch.zeros(0, len(self.names), dtype=torch.float64)
        self.r2.update(empty, empty)
        if self.fid is not None:
            self.fid.orig_dtype = torch.float32

    def update(
        self,
        estimate: torch.Tensor,
        target: torch.Tensor,
        estimate_codes: torch.Tensor | None = None,
        real_codes: torch.Tensor | None = None,
    ) -> None:
        """Add a batch: ``estimate (B, P)`` against ``target (B, P)``; the code images
        ``(B, 1, S, S)`` of both for the FID."""
        self.r2.update(estimate.double(), target.double())
        self.mae.update(estimate.float(), target.float())
        if self.fid is not None and estimate_codes is not None and real_codes is not None:
            self.fid.update(real_codes.float(), real=True)
            self.fid.update(estimate_codes.float(), real=False)

    def reset(self) -> None:
        self.r2.reset()
        self.mae.reset()
        if self.fid is not None:
            self.fid.reset()
        self._shape_states()

    def compute(self) -> dict[str, float]:
        """Every metric of :func:`property_metric_names` (NaN for what cannot be computed: R²
        of fewer than 2 items, an FID of fewer than 2 or without an extractor)."""
        nan = float("nan")
        try:
            r2 = self.r2.compute()
        except ValueError:  # fewer than 2 items
            r2 = torch.full((len(self.names),), nan)
        mae = self.mae.compute()
        fid = nan
        if self.fid is not None:
            try:
                fid = float(self.fid.compute())
            except RuntimeError:  # fewer than 2 items
                fid = nan
        out = {"mean_r2": float(r2.mean()), "mean_mae": float(mae.mean()), "fid": fid}
        out.update({f"r2_{p}": float(v) for p, v in zip(self.names, r2, strict=True)})
        out.update({f"mae_{p}": float(v) for p, v in zip(self.names, mae, strict=True)})
        return out
