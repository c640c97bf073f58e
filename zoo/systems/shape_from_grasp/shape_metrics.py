"""The shape-estimation metrics of one table row (the paper's Table III), accumulated over batches."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from zoo.geometry.meshing import grid_to_mesh, sample_mesh_surface
from zoo.metrics import (
    MMD2,
    ChamferDistance,
    Coverage,
    Density,
    ExteriorDistanceFieldError,
    OccupancyIoU,
    RayVisibilityError,
)

#: metric name -> True where higher is better (for the ↑/↓ of tables)
HIGHER_IS_BETTER = {
    "iou": True,
    "chamfer": False,
    "extdf": False,
    "rayv": False,
    "mmd2": False,
    "coverage": True,
    "density": True,
}
#: the metrics that compare an estimated shape with the true one
SHAPE_METRICS = ("iou", "chamfer", "extdf", "rayv")
#: the per-shape metrics that two rows can be compared on, shape by shape (paired differences)
PAIRED = ("iou", "extdf", "rayv")
# the bounds of a paired difference's interval point the same way as the metric
HIGHER_IS_BETTER |= {f"{m}{end}": HIGHER_IS_BETTER[m] for m in PAIRED for end in ("_low", "_high")}


class ShapeRowMetrics(nn.Module):
    """IoU, Chamfer (on meshes), extDF and RayV of estimated occupancy grids, and MMD², Coverage
    and Density of their latents against the real latents.

    A module of torchmetrics metrics: their states move with it (``.to(device)``) and are
    synchronised over processes by :meth:`compute`, which every process must call.

    Args:
        chamfer_points: surface samples of each estimated mesh for the Chamfer distance.
        coverage_k: neighbours of Coverage and Density.
        shapes: compare estimated shapes (an unconditional model has none: its row holds the
            generative metrics only).
        shape_metrics: the shape metrics kept, a subset of :data:`SHAPE_METRICS` (default:
            all; ``zoo touches`` keeps IoU and Chamfer, which its table reports).

    Raises:
        ValueError: an unknown name in ``shape_metrics``.
    """

    def __init__(
        self,
        chamfer_points: int = 2048,
        coverage_k: int = 5,
        shapes: bool = True,
        shape_metrics: Sequence[str] | None = None,
    ) -> None:
        super().__init__()
        self.chamfer_points = chamfer_points
        kept = SHAPE_METRICS if shape_metrics is None else tuple(shape_metrics)
        unknown = sorted(set(kept) - set(SHAPE_METRICS))
        if unknown:
            raise ValueError(f"unknown shape metrics {unknown}; choose from {SHAPE_METRICS}")
        made = {
            "iou": OccupancyIoU,
            "chamfer": ChamferDistance,
            "extdf": ExteriorDistanceFieldError,
            "rayv": RayVisibilityError,
        }
        self.shape = nn.ModuleDict({name: made[name]() for name in kept} if shapes else {})
        self.generative = nn.ModuleDict(
            {"mmd2": MMD2(), "coverage": Coverage(k=coverage_k), "density": Density(k=coverage_k)}
        )

    def update(
        self,
        probs: torch.Tensor | None,
        grid: torch.Tensor | None,
        surface: torch.Tensor | None,
        latents: torch.Tensor | None = None,
        real_latents: torch.Tensor | None = None,
        surface_seeds: Sequence[int] | None = None,
        index: torch.Tensor | None = None,
    ) -> None:
        """Add a batch: estimated ``probs (B, R, R, R)`` against the true ``grid (B, R, R, R)``
        and ``surface (B, N, 3)``; ``latents (B, D)`` against ``real_latents (B, D)``. Either
        part may be left out (``None``). ``surface_seeds`` (one per shape; default its place
        in the batch) seed the Chamfer distance's samples of each estimated mesh: give each
        shape its own, so that its value does not depend on the batch it is in. ``index (B,)``
        names the shapes, for :meth:`per_shape`.

        Raises:
            ValueError: shapes given to a row made with ``shapes=False``.
        """
        if probs is not None:
            if not self.shape:
                raise ValueError("this row compares no shapes (made with shapes=False)")
            self._update_shapes(probs, grid, surface, surface_seeds or range(len(probs)), index)
        if latents is not None and real_latents is not None:
            for metric in self.generative.values():
                metric.update(latents.float(), real_latents.float())

    def _update_shapes(
        self,
        probs: torch.Tensor,
        grid: torch.Tensor,
        surface: torch.Tensor,
        seeds: Sequence[int],
        index: torch.Tensor | None,
    ) -> None:
        probs = probs.float()
        for name in PAIRED:
            if name in self.shape:
                self.shape[name].update(probs, grid, index)
        if "chamfer" not in self.shape:
            return
        samples = [
            torch.from_numpy(
                sample_mesh_surface(grid_to_mesh(p.numpy()), self.chamfer_points, seed=seed)
            )
            for p, seed in zip(probs.cpu(), seeds, strict=True)
        ]
        self.shape["chamfer"].update(samples, list(surface.float()))

    def per_shape(self, name: str) -> np.ndarray:
        """``(S,)`` each shape's ``name`` (one of :data:`PAIRED`), ordered by shape index, every
        process's shapes (all processes must call it)."""
        metric = self.shape[name]
        with metric.sync_context():
            return metric.values().cpu().numpy()

    def reset(self) -> None:
        """Forget every batch added."""
        for metric in (*self.shape.values(), *self.generative.values()):
            metric.reset()

    def compute(self) -> dict[str, float]:
        """Every metric of the row, synchronised over processes (NaN for a generative metric
        with too few samples for its estimator)."""
        out = {name: float(m.compute()) for name, m in self.shape.items()}
        for name, metric in self.generative.items():
            try:
                out[name] = float(metric.compute())
            except ValueError:  # too few samples for the estimator (tiny runs)
                out[name] = float(np.nan)
        return out
