"""Inception-v3 features from a local weight file, ``feature_extractor/inception``: the usual
FID, where its weights are at hand (they cannot be downloaded here).

It wraps torch-fidelity's ``FeatureExtractorInceptionV3`` (the network torchmetrics' FID uses)
with ``feature_extractor_weights_path`` pointing at the file
(``pt_inception-2015-12-05-6726825d.pth``). Code images of one channel are repeated to three and
mapped from [-1, 1] to uint8, as Inception expects; they are resized to 299² inside.
torch-fidelity needs torchvision: ``pip install torch-fidelity`` beside a matching torchvision.
"""

from __future__ import annotations

from pathlib import Path

import torch

from zoo.errors import RecipeError
from zoo.models.feature_extractors.base import FeatureExtractor
from zoo.registry import FEATURE_EXTRACTORS


@FEATURE_EXTRACTORS.register("inception")
class InceptionFeatures(FeatureExtractor):
    """Inception-v3's 2048-d pool features of ``(B, 1 or 3, S, S)`` images in [-1, 1].

    Args:
        weights: the local weight file of torch-fidelity's Inception-v3.
        features: ``2048`` (pool), ``768``, ``192`` or ``64``.
    """

    def __init__(self, weights: str, features: int = 2048) -> None:
        super().__init__()
        if not Path(weights).is_file():
            raise RecipeError(f"feature_extractor/inception: no weight file {weights}")
        try:
            from torch_fidelity.feature_extractor_inceptionv3 import FeatureExtractorInceptionV3
        except Exception as exc:  # not installed, or a torchvision that does not load
            raise RecipeError(
                "feature_extractor/inception needs torch-fidelity (and a torchvision matching "
                f"torch): {type(exc).__name__}: {exc}; or use feature_extractor/code_encoder"
            ) from exc
        self.net = FeatureExtractorInceptionV3(
            name="inception-v3-compat",
            features_list=[str(features)],
            feature_extractor_weights_path=str(weights),
        ).eval()
        self.num_features = features

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        if images.shape[1] == 1:
            images = images.expand(-1, 3, -1, -1)
        pixels = ((images.clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)
        (features,) = self.net(pixels)
        return features.reshape(len(images), -1)
