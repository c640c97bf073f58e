"""Pictures of what people would rather look at than read."""

from zoo.viz.grasp_figure import plot_shapes_with_grasps

__all__ = ["plot_shapes_with_grasps"]
