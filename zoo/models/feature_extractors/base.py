"""What a feature extractor of the Fréchet distance provides."""

from __future__ import annotations

import torch
from torch import nn


class FeatureExtractor(nn.Module):
    """``(B, C, S, S)`` images -> ``(B, num_features)`` features, frozen and in eval mode once
    trained. torchmetrics' ``FrechetInceptionDistance(feature=extractor)`` takes one as it is:
    :attr:`num_features` spares it a probe at 299².

    ``trained_in_stage``: its weights come from a required stage (``requires: {features: ...}``)
    rather than its constructor.
    """

    zoo_kind = "feature_extractor"
    num_features: int
    trained_in_stage: bool = False

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError
