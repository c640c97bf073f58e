"""What the systems share of geometry (no torch): shapes, occupancy, mesh files and meshing.

:func:`make_shape` draws the procedural watertight shapes, :class:`OccupancyOracle` labels
points inside them, :func:`load_mesh` reads a user's mesh as a normalised watertight volume,
:func:`grid_to_mesh` meshes an occupancy grid. A system's own simulator (the four-finger hand,
the parallel-jaw gripper, the table scene) lives in its folder (``zoo/systems/<name>/``).
"""

from typing import Any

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
from zoo.moved import moved_name

__all__ = [
    "FAMILIES",
    "MeshError",
    "OccupancyOracle",
    "grid_points",
    "grid_to_mesh",
    "load_mesh",
    "make_shape",
    "normalize_mesh",
    "occupancy_grid",
    "sample_mesh_surface",
    "sample_query_points",
    "sample_surface",
]


def __getattr__(name: str) -> Any:  # the grasp simulation's names, exported here before 0.2.0
    return moved_name(__name__, name)
