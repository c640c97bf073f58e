"""The shared task layer: LightningModules that wire models, objectives and metrics into a stage.

:class:`Task` is the base of every stage; :class:`EvaluationTableTask` the base of a stage
evaluated as a table of rows; :class:`LatentGenerativeTask` the generic core of the latent
generative models, of which the systems' ``task/latent_flow``, ``task/voxel_ldm`` and
``task/world_model`` (``zoo/systems/``) are specialisations. Nothing here knows a system.

The rim every task shares, written once: :class:`RequiredStage` (the table of the stages a task
requires), :class:`OptimizerSpec` (its optimisers, under one schedule rule), the pictures
callback (:mod:`zoo.tasks.pictures`) and the sampler behind ``zoo sample``
(:mod:`zoo.tasks.sampler`).
"""

from typing import Any

from zoo.moved import moved_name
from zoo.tasks.base import Task
from zoo.tasks.evaluation_table import EvaluationTableTask
from zoo.tasks.latent_generative import LatentGenerativeTask
from zoo.tasks.optimizers import OptimizerSpec
from zoo.tasks.required_stages import RequiredStage

__all__ = ["EvaluationTableTask", "LatentGenerativeTask", "OptimizerSpec", "RequiredStage", "Task"]


def __getattr__(name: str) -> Any:  # the system tasks this package exported before 0.2.0
    return moved_name(__name__, name)
