"""Parallel-jaw grasps drawn on a mesh and its seen cloud (the pre-grasp paper's Fig. 4)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from zoo.systems.pregrasp.gripper import ParallelJawGripper
from zoo.viz.figures import cube_axes, draw_mesh, new_figure, save_figure


def _outline(gripper: ParallelJawGripper) -> list[np.ndarray]:
    """The gripper's outline in the hand frame: polylines of the fingers and the stem."""
    h, z0, z1 = gripper.opening / 2, gripper.finger_base, gripper.finger_tip
    fingers = np.array([[-h, 0, z1], [-h, 0, z0], [h, 0, z0], [h, 0, z1]])
    stem = np.array([[0, 0, z0], [0, 0, 0]])
    return [fingers, stem]


def draw_grasps(
    path: str | os.PathLike,
    mesh: trimesh.Trimesh | None,
    cloud: np.ndarray,
    poses: np.ndarray,
    success: Sequence[bool],
    gripper: ParallelJawGripper,
    title: str = "",
    views: Sequence[tuple[float, float]] = ((25, 45), (25, 135)),
) -> Path:
    """Write a PNG of the mesh (translucent), the seen cloud (grey dots) and each grasp
    ``poses (K, 4, 4)`` as the gripper's outline, green where ``success`` and red where not,
    the first (best-ranked) drawn thickest; one panel per ``(elevation, azimuth)`` view."""
    fig = new_figure(4.2 * len(views), 4.4)
    for v, (elevation, azimuth) in enumerate(views):
        ax = fig.add_subplot(1, len(views), v + 1, projection="3d")
        if mesh is not None:
            draw_mesh(ax, mesh, alpha=0.15)
        pts = np.asarray(cloud)[::2]
        ax.scatter(*pts.T, s=1.5, color="0.35", depthshade=False)
        for rank, (pose, ok) in enumerate(zip(poses, success, strict=True)):
            for line in _outline(gripper):
                world = line @ pose[:3, :3].T + pose[:3, 3]
                ax.plot(*world.T, color="tab:green" if ok else "tab:red",
                        lw=2.6 if rank == 0 else 1.2)  # fmt: skip
        cube_axes(ax)
        ax.view_init(elevation, azimuth)
    if title:
        fig.suptitle(f"{title} (green: force closure on the true mesh)", fontsize=9)
    return save_figure(fig, path)
