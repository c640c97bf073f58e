"""The shape-estimation metrics of one table row (the seed's Table III), accumulated over batches."""

from __future__ import annotations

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


class ShapeRowMetrics(nn.Module):
    """IoU, Chamfer (on meshes), extDF and RayV of estimated occupancy grids, and MMD², Coverage
    and Density of their latents against the real latents.

    Args:
        chamfer_points: surface samples of each estimated mesh for the Chamfer distance.
        coverage_k: neighbours of Coverage and Density.
    """

    def __init__(self, chamfer_points: int = 2048, coverage_k: int = 5) -> None:
        super().__init__()
        self.chamfer_points = chamfer_points
        self.shape = nn.ModuleDict(
            {
                "iou": OccupancyIoU(),
                "chamfer": ChamferDistance(),
                "extdf": ExteriorDistanceFieldError(),
                "rayv": RayVisibilityError(),
            }
        )
        self.generative = nn.ModuleDict(
            {"mmd2": MMD2(), "coverage": Coverage(k=coverage_k), "density": Density(k=coverage_k)}
        )
        self._has_latents = False
        self._has_shapes = False

    def update(
        self,
        probs: torch.Tensor | None,
        grid: torch.Tensor | None,
        surface: torch.Tensor | None,
        latents: torch.Tensor | None = None,
        real_latents: torch.Tensor | None = None,
    ) -> None:
        """Add a batch: estimated ``probs (B, R, R, R)`` against the true ``grid (B, R, R, R)``
        and ``surface (B, N, 3)``; ``latents (B, D)`` against ``real_latents (B, D)``. Either
        part may be left out (``None``): an unconditional model has no shape to compare."""
        if probs is not None:
            self._update_shapes(probs, grid, surface)
        if latents is not None and real_latents is not None:
            self._has_latents = True
            for metric in self.generative.values():
                metric.update(latents.float().cpu(), real_latents.float().cpu())

    def _update_shapes(
        self, probs: torch.Tensor, grid: torch.Tensor, surface: torch.Tensor
    ) -> None:
        self._has_shapes = True
        probs, grid = probs.float().cpu(), grid.cpu()
        self.shape["iou"].update(probs, grid)
        self.shape["extdf"].update(probs, grid)
        self.shape["rayv"].update(probs, grid)
        samples = [
            torch.from_numpy(
                sample_mesh_surface(grid_to_mesh(p.numpy()), self.chamfer_points, seed=i)
            )
            for i, p in enumerate(probs)
        ]
        self.shape["chamfer"].update(samples, list(surface.float().cpu()))

    def compute(self) -> dict[str, float]:
        out = {}
        if self._has_shapes:
            out.update({name: float(m.compute()) for name, m in self.shape.items()})
        if self._has_latents:
            for name, metric in self.generative.items():
                try:
                    out[name] = float(metric.compute())
                except ValueError:  # too few samples for the estimator (tiny runs)
                    out[name] = float(np.nan)
        return out
