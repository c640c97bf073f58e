"""Feature extractors of images for the Fréchet distance (``feature_extractor/<name>``): FID
with a network that needs no download (:mod:`zoo.models.feature_extractors.gasf_encoder`, trained
in its own stage) or Inception-v3 from a local weight file."""

from zoo.models.feature_extractors.base import FeatureExtractor
from zoo.models.feature_extractors.gasf_encoder import CodeAutoencoder, CodeEncoder
from zoo.models.feature_extractors.inception import InceptionFeatures

__all__ = ["CodeAutoencoder", "CodeEncoder", "FeatureExtractor", "InceptionFeatures"]
