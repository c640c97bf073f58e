"""Seed 002's tasks: tactile properties of surfaces from images, by a CNN
(``task/tactile_regression``) or a conditional GAN of GASF codes (``task/gasf_gan``), the FID
feature stage of their code images (``task/code_features``) and the GAN's visual-tactile
clusters (``task/vt_clusters``)."""

from zoo.tasks.tactile.clusters import VisualTactileClusterTask
from zoo.tasks.tactile.code_features import CodeFeatureTask
from zoo.tasks.tactile.estimation import TactileEstimationTask
from zoo.tasks.tactile.gan import GASFGANTask
from zoo.tasks.tactile.regression import TactileRegressionTask

__all__ = [
    "CodeFeatureTask",
    "GASFGANTask",
    "TactileEstimationTask",
    "TactileRegressionTask",
    "VisualTactileClusterTask",
]
