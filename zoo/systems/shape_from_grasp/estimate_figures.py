"""The pictures of the flow stage's evaluation: each pictured shape of the first evaluated split
(test) beside its estimates (the paper's Fig. 5)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch


class ShapeEstimateFigures:
    """Collects shapes of one split with their estimates, then pictures each in a PNG (the task
    chooses which: those of index below its ``pictures``, so every process pictures its own)."""

    def __init__(self) -> None:
        self.figures: list[dict[str, Any]] = []

    def add(
        self,
        batch: dict[str, torch.Tensor],
        i: int,
        estimates: dict[str, torch.Tensor],
        split: str,
    ) -> None:
        """Keep item ``i`` of a ``split`` batch with its estimated grids ``(R, R, R)`` by row
        name."""
        mask = batch["contact_mask"][i]
        self.figures.append(
            {
                "split": split,
                "index": int(batch["index"][i]),
                "truth": batch["grid"][i].float().cpu().numpy(),
                "estimates": {k: v.cpu().numpy() for k, v in estimates.items()},
                "contacts": batch["contacts"][i][mask].cpu().numpy(),
                "normals": batch["normals"][i][mask].cpu().numpy(),
            }
        )

    def write(self, folder: Path) -> list[Path]:
        """``<split>_<index>.png`` for each collected shape, in ``folder``; returns the paths."""
        from zoo.systems.shape_from_grasp.shape_estimates import plot_shape_estimates

        return [
            plot_shape_estimates(
                f["truth"],
                f["estimates"],
                f["contacts"],
                f["normals"],
                folder / f"{f['split']}_{f['index']:04d}.png",
                title=f"{f['split']} shape {f['index']}",
            )
            for f in self.figures
        ]
