"""What zoo's pictures share: bare Agg figures, meshes and contacts on the cube's axes
(:mod:`zoo.viz.figures`). Each system's pictures live in its folder (``zoo/systems/<name>/``)."""

from typing import Any

from zoo.moved import moved_name


def __getattr__(name: str) -> Any:  # plot_shapes_with_grasps, exported here before 0.2.0
    return moved_name(__name__, name)
