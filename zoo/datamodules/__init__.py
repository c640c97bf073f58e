"""LightningDataModules: procedural data, caches, loaders for real formats.

Importing ``zoo.datamodules.grasps`` registers zoo's own datamodules (the registry does it when
a name is first asked for). This package itself imports nothing heavy, so that the processes of
a preparation pool (``zoo.datamodules.grasp_data``) start without Lightning and torch.
"""

from __future__ import annotations

from typing import Any

__all__ = ["GraspDataModule", "ShapeGraspDataset"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from zoo.datamodules import grasps

        return getattr(grasps, name)
    raise AttributeError(f"module 'zoo.datamodules' has no attribute {name!r}")
