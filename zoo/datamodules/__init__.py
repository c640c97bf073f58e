"""LightningDataModules: procedural data, caches, loaders for real formats.

Importing this package registers zoo's own datamodules.
"""

from zoo.datamodules.grasps import GraspDataModule, ShapeGraspDataset

__all__ = ["GraspDataModule", "ShapeGraspDataset"]
