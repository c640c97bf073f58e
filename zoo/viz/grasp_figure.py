"""Picture of shapes with their simulated grasps, in the style of the seed's Fig. 2."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from zoo.geometry.grasps import Grasp
from zoo.geometry.hand import HandModel

_MAX_FACES = 2000
_ARROW = 0.06


def decimate(mesh: trimesh.Trimesh, max_faces: int = _MAX_FACES) -> trimesh.Trimesh:
    """At most ``max_faces`` faces, by open3d's quadric decimation (drawing only)."""
    if len(mesh.faces) <= max_faces:
        return mesh
    import open3d as o3d

    legacy = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(mesh.vertices, dtype=np.float64)),
        o3d.utility.Vector3iVector(np.asarray(mesh.faces, dtype=np.int32)),
    )
    small = legacy.simplify_quadric_decimation(target_number_of_triangles=max_faces)
    faces = np.asarray(small.triangles)
    if len(faces) == 0:  # decimation can give up on odd meshes: thin out faces instead
        return trimesh.Trimesh(mesh.vertices, mesh.faces[:: len(mesh.faces) // max_faces + 1])
    return trimesh.Trimesh(np.asarray(small.vertices), faces, process=False)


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
    ax.quiver(*tips.T, *axes.T, length=_ARROW, color="red", linewidth=1.0)
    if len(grasp.contacts):
        ax.scatter(*grasp.contacts.T, color="hotpink", s=10, depthshade=False)
        ax.quiver(*grasp.contacts.T, *grasp.normals.T, length=_ARROW, color="blue", linewidth=0.8)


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
    # a bare Agg figure: no pyplot state, no display, the global backend left alone
    fig = Figure(figsize=(3.2 * cols, 3.2 * rows))
    FigureCanvasAgg(fig)
    for i, (mesh, grasp) in enumerate(zip(meshes, grasps, strict=True)):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        small = decimate(mesh)
        v = np.asarray(small.vertices)
        ax.plot_trisurf(
            v[:, 0],
            v[:, 1],
            v[:, 2],
            triangles=small.faces,
            color="lightsteelblue",
            alpha=0.25,
            linewidth=0.0,
            shade=True,
        )
        if grasp is not None:
            _draw_hand(ax, grasp, hand)
        ax.set(xlim=(-0.5, 0.5), ylim=(-0.5, 0.5), zlim=(-0.5, 0.5))
        ax.set_box_aspect((1, 1, 1))
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
        if titles is not None:
            ax.set_title(titles[i], fontsize=9)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out
