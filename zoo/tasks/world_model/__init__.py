"""Seed 003's action-conditioned visual prediction: ``task/world_model``, a thin specialisation of
the generic core over robot camera frames, its rollout table, and ``task/frame_denoiser``, the
stage that pretrains an encoder on the frames."""

from zoo.tasks.world_model.evaluation import RolloutMetrics
from zoo.tasks.world_model.frame_denoiser import FrameDenoiserTask
from zoo.tasks.world_model.task import WorldModelTask

__all__ = ["FrameDenoiserTask", "RolloutMetrics", "WorldModelTask"]
