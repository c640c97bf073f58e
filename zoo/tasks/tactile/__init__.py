"""Seed 002's tasks: tactile properties of surfaces from images (``task/tactile_regression``)
and the FID feature stage of their code images (``task/code_features``)."""

from zoo.tasks.tactile.code_features import CodeFeatureTask
from zoo.tasks.tactile.regression import TactileRegressionTask

__all__ = ["CodeFeatureTask", "TactileRegressionTask"]
