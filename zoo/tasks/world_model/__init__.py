"""Seed 003's action-conditioned visual prediction: ``task/world_model``, a thin specialisation of
the generic core over robot camera frames, and its rollout table."""

from zoo.tasks.world_model.evaluation import RolloutMetrics
from zoo.tasks.world_model.task import WorldModelTask

__all__ = ["RolloutMetrics", "WorldModelTask"]
