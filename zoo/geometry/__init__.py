"""Meshes, occupancy labelling, ray casting and grasp simulation (no torch).

The procedural stand-in for the seed's "ShapeNet meshes + DLR-Hand-II grasp simulation":
:func:`make_shape` draws watertight shapes, :class:`OccupancyOracle` labels points,
:func:`simulate_grasps` closes a kinematic :class:`HandModel` on them.
"""

from zoo.geometry.grasps import DEFAULT_MIN_QUALITY, Grasp, grasp_quality, simulate_grasps
from zoo.geometry.hand import HAND_CONFIG_DIM, HandModel, HandPose, config_from_pose
from zoo.geometry.mesh_io import MeshError, load_mesh
from zoo.geometry.meshing import grid_to_mesh, sample_mesh_surface
from zoo.geometry.occupancy import (
    OccupancyOracle,
    grid_points,
    occupancy_grid,
    sample_query_points,
    sample_surface,
)
from zoo.geometry.shapes import FAMILIES, make_shape, normalize_mesh

__all__ = [
    "DEFAULT_MIN_QUALITY",
    "FAMILIES",
    "HAND_CONFIG_DIM",
    "Grasp",
    "HandModel",
    "HandPose",
    "MeshError",
    "OccupancyOracle",
    "config_from_pose",
    "grasp_quality",
    "grid_points",
    "grid_to_mesh",
    "load_mesh",
    "make_shape",
    "normalize_mesh",
    "occupancy_grid",
    "sample_mesh_surface",
    "sample_query_points",
    "sample_surface",
    "simulate_grasps",
]
