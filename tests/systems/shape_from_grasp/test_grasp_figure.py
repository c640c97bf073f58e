"""The grasp picture is written as a PNG without a display."""

from __future__ import annotations

import numpy as np
import pytest

from zoo.geometry import OccupancyOracle, make_shape
from zoo.systems.shape_from_grasp.grasp_figure import plot_shapes_with_grasps
from zoo.systems.shape_from_grasp.grasp_simulation import simulate_grasps


def test_plot_shapes_with_grasps_writes_a_png(tmp_path) -> None:
    rng = np.random.default_rng(0)
    meshes = [make_shape("superquadric", rng), make_shape("composite", rng)]  # > 2000 faces
    grasps = [simulate_grasps(meshes[0], OccupancyOracle(meshes[0]), rng, 1)[0], None]
    path = plot_shapes_with_grasps(meshes, grasps, tmp_path / "pics" / "grasps.png", ["a", "b"])
    assert path == tmp_path / "pics" / "grasps.png"
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 10_000


def test_plot_needs_one_grasp_per_mesh(tmp_path) -> None:
    mesh = make_shape("box", np.random.default_rng(1))
    with pytest.raises(ValueError, match="one grasp"):
        plot_shapes_with_grasps([mesh], [], tmp_path / "x.png")
