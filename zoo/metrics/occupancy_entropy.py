"""Mean binary entropy of predicted occupancy: the paper's "entropy" of Table I (confidence)."""

from __future__ import annotations

import torch
from torchmetrics import Metric

from zoo.registry import METRICS


@METRICS.register("occupancy_entropy")
class OccupancyEntropy(Metric):
    """Mean binary entropy, in nats, of occupancy probabilities: lower is a more confident model.

    ``H(p) = -p ln p - (1 - p) ln(1 - p)`` for every predicted probability, averaged over all of
    them (0 for a decoder sure of every voxel, ``ln 2 ~ 0.693`` for one that always says 0.5).
    ``update(probs)`` takes probabilities of any shape, e.g. decoded grids ``(B, R, R, R)``; zoo's
    VAE stage feeds it the decoded val grids, so most of the values are far from the surface.

    Example:
        >>> metric = OccupancyEntropy()
        >>> metric.update(torch.tensor([0.5, 0.0, 1.0, 0.5]))
        >>> round(float(metric.compute()), 4)  # (ln 2 + 0 + 0 + ln 2) / 4
        0.3466
    """

    higher_is_better = False
    full_state_update = False

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_state("total", torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, probs: torch.Tensor) -> None:
        if probs.is_floating_point() is False:
            raise ValueError("OccupancyEntropy takes probabilities (a float tensor), not labels")
        p = probs.detach().double().clamp(0, 1)
        entropy = -(torch.special.xlogy(p, p) + torch.special.xlogy(1 - p, 1 - p))
        self.total += entropy.sum()
        self.count += p.numel()

    def compute(self) -> torch.Tensor:
        return (self.total / self.count.clamp(min=1)).float()
