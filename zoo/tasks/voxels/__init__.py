"""Seed 001's stages over occupancy grids: the voxel VAE (``task/voxel_vae``), the classifier
that scores samples (``task/voxel_classifier``) and the voxel latent diffusion
(``task/voxel_ldm``), a thin specialisation of the generic core."""

from zoo.tasks.voxels.classifier import VoxelClassifierTask, VoxelCNN
from zoo.tasks.voxels.evaluation import VoxelRowMetrics
from zoo.tasks.voxels.ldm import VoxelLDMTask, sample_grids
from zoo.tasks.voxels.vae import VoxelVAETask

__all__ = [
    "VoxelCNN",
    "VoxelClassifierTask",
    "VoxelLDMTask",
    "VoxelRowMetrics",
    "VoxelVAETask",
    "sample_grids",
]
