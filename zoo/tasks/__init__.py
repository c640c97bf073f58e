"""LightningModules that wire models, objectives and metrics into a trainable stage.

:class:`Task` is the base of every stage; :class:`LatentGenerativeTask` the generic core of the
latent generative models, of which ``task/latent_flow`` (:mod:`zoo.tasks.grasps`) and
``task/voxel_ldm`` (:mod:`zoo.tasks.voxels`) and ``task/world_model`` (:mod:`zoo.tasks.world_model`)
are specialisations.
"""

from zoo.tasks.base import Task
from zoo.tasks.grasps import LatentFlowTask
from zoo.tasks.latent_generative import LatentGenerativeTask
from zoo.tasks.vae import VAETask
from zoo.tasks.voxels import VoxelClassifierTask, VoxelLDMTask, VoxelVAETask
from zoo.tasks.world_model import WorldModelTask

__all__ = [
    "LatentFlowTask",
    "LatentGenerativeTask",
    "Task",
    "VAETask",
    "VoxelClassifierTask",
    "VoxelLDMTask",
    "VoxelVAETask",
    "WorldModelTask",
]
