"""LightningModules that wire models, objectives and metrics into a trainable stage.

Importing this package registers zoo's own tasks.
"""

from zoo.tasks.base import Task
from zoo.tasks.latent_flow import LatentFlowTask
from zoo.tasks.vae import VAETask

__all__ = ["LatentFlowTask", "Task", "VAETask"]
