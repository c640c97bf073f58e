"""Picture of shapes with their simulated grasps, in the style of the paper's Fig. 2."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from zoo.systems.shape_from_grasp.grasp_simulation import Grasp
from zoo.systems.shape_from_grasp.hand import HandModel
from zoo.viz.figures import ARROW, cube_axes, draw_contacts, draw_mesh, new_figure, save_figure


def _draw_hand(ax, grasp: Grasp, hand: HandModel) -> None:
    pose = hand.forward_kinematics(grasp.hand_config)
    for chain in pose.joints:
        ax.plot(*chain.T, color="0.45", lw=1.5)
    half = np.asarray(hand.palm_size) / 2
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * half
    palm = np.c_[corners, np.zeros(5), np.ones(5)] @ pose.base_pose.T
    ax.plot(*palm[:, :3].T, color="0.45", lw=1.0)
    tips = grasp.fingertip_pos
    axes = grasp.fingertip_rot[:, :, 2]
    ax.scatter(*tips.T, color="gold", s=18, depthshade=False, edgecolors="k", linewidths=0.3)
    ax.quiver(*tips.T, *axes.T, length=ARROW, color="red", linewidth=1.0)
    draw_contacts(ax, grasp.contacts, grasp.normals)


def plot_shapes_with_grasps(
    meshes: Sequence[trimesh.Trimesh],
    grasps: Sequence[Grasp | None],
    path: str | os.PathLike,
    titles: Sequence[str] | None = None,
    hand: HandModel | None = None,
) -> Path:
    """Draw each shape with one grasp: contacts, normals, fingertips and finger links.

    Parameters
    ----------
    meshes : sequence of trimesh.Trimesh
        Shapes inside [-0.5, 0.5]^3, drawn as light translucent surfaces (decimated to at most
        2000 faces).
    grasps : sequence of Grasp or None
        One per mesh (None: the shape alone). Contacts pink with blue normals, fingertips
        yellow with red arrows along their distal links, finger links and palm grey.
    path : str or os.PathLike
        Where to write the PNG; parent folders are created.
    titles : sequence of str, optional
        One per mesh.
    hand : HandModel, optional
        Hand the grasps were simulated with (to draw its links); defaults to ``HandModel()``.

    Returns
    -------
    pathlib.Path
        The written PNG.
    """
    if len(grasps) != len(meshes):
        raise ValueError(f"give one grasp (or None) per mesh: {len(meshes)} meshes, {len(grasps)}")
    if titles is not None and len(titles) != len(meshes):
        raise ValueError(f"give one title per mesh: {len(meshes)} meshes, {len(titles)} titles")
    if len(meshes) == 0:
        raise ValueError("nothing to draw: give at least one mesh")
    hand = hand or HandModel()
    cols = min(len(meshes), 4)
    rows = math.ceil(len(meshes) / cols)
    fig = new_figure(3.2 * cols, 3.2 * rows)
    for i, (mesh, grasp) in enumerate(zip(meshes, grasps, strict=True)):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        draw_mesh(ax, mesh, alpha=0.25)
        if grasp is not None:
            _draw_hand(ax, grasp, hand)
        cube_axes(ax)
        if titles is not None:
            ax.set_title(titles[i], fontsize=9)
    return save_figure(fig, path, dpi=110)


def picture_split(datamodule, split: str, count: int, out: Path) -> Path:
    """The first ``count`` shapes of a grasp datamodule's ``split`` with their first grasp, as
    the PNG ``out`` (``zoo prepare``, ``zoo show-data``).

    Raises:
        UsageError: ``split`` is empty or unknown.
    """
    from zoo.errors import UsageError

    datamodule.setup()
    if split not in datamodule.splits:
        raise UsageError(
            f"split {split!r} is empty or unknown; splits: {', '.join(datamodule.splits)}"
        )
    data = datamodule.splits[split]
    picks = range(min(count, len(data)))
    titles = [f"{split} {i}: {data.families[data.arrays['family'][i]]}" for i in picks]
    return plot_shapes_with_grasps(
        [data.mesh(i) for i in picks], [data.grasp(i, 0) for i in picks], out, titles=titles
    )
