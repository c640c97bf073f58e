"""What the voxel latent diffusion's evaluation measures, row by row, and how its retrieval
baselines choose a training shape.

A row's measures depend on what the model is conditioned on (:data:`CONDITION_KINDS`):

==============  ==============================================================================
measure         meaning, and which rows have it
==============  ==============================================================================
``mmd_cd``,     PointFlow's set metrics of the row's surface clouds against the real ones
``cov_cd``,     (:class:`zoo.metrics.PointFlowMetrics`); every row
``1nna_cd``
``occupancy``   the share of occupied voxels; every row
``accuracy``    the classifier stage's accuracy against the family the condition names (the
                class, or the prompt's noun); val only, not ``uncond``
``attribute``   text: the share of samples whose bounding box has the height word their prompt
                says (``tall``/``flat``, read off the prompt given; prompts without one are
                skipped), every row
``iou``,        image: IoU of the 0.5 level sets and Chamfer distance of the surfaces against
``chamfer``     the shape the views came from (the cameras are fixed, so the yaw is
                known), every row
==============  ==============================================================================

``uncond`` and the ceiling ``vae_recon`` carry the same measures as the model's row where they
apply, so the table reads chance level, model and ceiling side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torchmetrics import MeanMetric

from zoo.geometry.prompts import (
    HEIGHT_CLASSES,
    VOCABULARY,
    grid_extents,
    height_word,
    prompt_height,
)
from zoo.metrics import ChamferDistance, OccupancyIoU, PointFlowMetrics

#: what a conditioner's batch key says the model is conditioned on
CONDITION_KINDS = {"family": "class", "prompt": "text", "views": "image"}


@dataclass(frozen=True)
class RowMeasures:
    """Which measures beyond the set metrics and the occupancy a row has (module docstring)."""

    accuracy: bool = False
    attribute: bool = False
    paired: bool = False


def prompt_heights(prompts: torch.Tensor) -> torch.Tensor:
    """The height class each prompt ``(B, L)`` asks for, ``(B,)`` (0: none)."""
    return torch.tensor(
        [prompt_height(ids) for ids in prompts.cpu().numpy()], device=prompts.device
    )


def sample_heights(grids: torch.Tensor) -> torch.Tensor:
    """The height word's class ``(B,)`` (an index into ``HEIGHT_CLASSES``) of each grid
    ``(B, R, R, R)`` bool, read off its occupied bounding box as the prompts' were."""
    return torch.tensor(
        [HEIGHT_CLASSES.index(height_word(grid_extents(g))) for g in grids.cpu().numpy()],
        device=grids.device,
    )


class VoxelRowMetrics(nn.Module):
    """One row of the voxel evaluation (module docstring).

    Args:
        measures: the measures beyond the set metrics and the occupancy.
    """

    def __init__(self, measures: RowMeasures = RowMeasures()) -> None:
        super().__init__()
        self.measures = measures
        self.clouds = PointFlowMetrics()
        self.occupancy = MeanMetric()
        self.accuracy = MeanMetric() if measures.accuracy else None
        self.attribute = MeanMetric() if measures.attribute else None
        self.iou = OccupancyIoU() if measures.paired else None
        self.chamfer = ChamferDistance() if measures.paired else None

    def update(
        self,
        clouds: torch.Tensor,
        real_clouds: torch.Tensor,
        grids: torch.Tensor,
        real_grids: torch.Tensor,
        correct: torch.Tensor | None = None,
        heights: torch.Tensor | None = None,
    ) -> None:
        """``clouds (B, N, 3)`` of the row and ``real_clouds (B, N, 3)``, the row's grids and
        the real ones ``(B, R, R, R)`` bool; for ``accuracy`` whether the classifier named the
        asked family, ``correct (B,)`` bool; for ``attribute`` the height classes the prompts
        ask for, ``heights (B,)`` (:func:`zoo.geometry.prompts.prompt_height`; 0: none)."""
        self.clouds.update(clouds, real_clouds)
        self.occupancy.update(grids.flatten(1).float().mean(1))
        if self.accuracy is not None:
            self.accuracy.update(correct.float())
        if self.attribute is not None:
            named = heights > 0
            if bool(named.any()):
                self.attribute.update((sample_heights(grids) == heights)[named].float())
        if self.iou is not None:
            self.iou.update(grids, real_grids)
            self.chamfer.update(clouds, real_clouds)

    def reset(self) -> None:
        for metric in self.children():
            metric.reset()

    def compute(self) -> dict[str, torch.Tensor]:
        out = dict(self.clouds.compute())
        out["occupancy"] = self.occupancy.compute()
        for name in ("accuracy", "attribute", "iou", "chamfer"):
            metric = getattr(self, name)
            if metric is not None:
                out[name] = metric.compute()
        return out


def nearest_with_ties(distances: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """For each row of ``distances (B, N)`` the column of least distance; among equal least
    distances the ``floor(u * k)``-th of the ``k`` tied (``u (B,)`` uniform in [0, 1): a
    seeded choice)."""
    tied = distances <= distances.min(dim=1, keepdim=True).values
    counts = tied.sum(dim=1)
    pick = (u * counts).long().clamp(max=counts - 1)
    order = torch.cumsum(tied.long(), dim=1) - 1  # rank of each tied column
    return ((order == pick[:, None]) & tied).long().argmax(dim=1)


def word_counts(ids: np.ndarray | torch.Tensor) -> torch.Tensor:
    """Bag-of-words vectors ``(..., len(VOCABULARY))`` of token ids ``(..., L)``, padding
    dropped: the prompt embedding of the text retrieval baseline."""
    ids = torch.as_tensor(ids).long()
    counts = torch.zeros(*ids.shape[:-1], len(VOCABULARY))
    counts.scatter_add_(-1, ids.cpu(), torch.ones(ids.shape))
    counts[..., 0] = 0
    return counts


def view_features(views: np.ndarray | torch.Tensor, chosen: tuple[int, ...]) -> torch.Tensor:
    """Flattened views ``(B, V' * 4 * (H / 2) * (W / 2))`` of ``chosen`` from decoded views
    ``(B, V, 4, H, W)``, average-pooled 2x: the image retrieval baseline's features."""
    views = torch.as_tensor(views).float()[:, list(chosen)]
    b, v = views.shape[:2]
    pooled = nn.functional.avg_pool2d(views.flatten(0, 1), 2)
    return pooled.reshape(b, -1)
