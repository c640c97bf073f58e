"""Pieces shared by zoo's pictures: bare Agg figures, meshes and contacts on the cube's axes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

_MAX_FACES = 2000
ARROW = 0.06


def new_figure(width: float, height: float) -> Figure:
    """A bare Agg figure: no pyplot state, no display, the global backend left alone."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Lay out and write ``fig`` as a PNG (parent folders created); returns the path."""
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out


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


def draw_mesh(ax, mesh: trimesh.Trimesh, alpha: float = 0.25) -> None:
    """A light translucent surface of ``mesh`` (decimated to at most 2000 faces)."""
    small = decimate(mesh)
    v = np.asarray(small.vertices)
    ax.plot_trisurf(
        v[:, 0],
        v[:, 1],
        v[:, 2],
        triangles=small.faces,
        color="lightsteelblue",
        alpha=alpha,
        linewidth=0.0,
        shade=True,
    )


def draw_contacts(ax, contacts: np.ndarray, normals: np.ndarray, size: float = 10) -> None:
    """Contacts ``(K, 3)`` as pink points with their normals as short blue arrows."""
    if len(contacts):
        ax.scatter(*contacts.T, color="hotpink", s=size, depthshade=False)
        ax.quiver(*contacts.T, *normals.T, length=ARROW, color="blue", linewidth=0.8)


def cube_axes(ax) -> None:
    """Equal axes on the cube [-0.5, 0.5]^3, without ticks."""
    ax.set(xlim=(-0.5, 0.5), ylim=(-0.5, 0.5), zlim=(-0.5, 0.5))
    ax.set_box_aspect((1, 1, 1))
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])


def render_voxels(probs: np.ndarray, axis: int = 1, opacity: float = 0.6) -> np.ndarray:
    """Front-to-back compositing of an occupancy grid along ``axis``: colour is depth, each
    voxel's opacity is ``opacity * p`` (the paper's Fig. 3 style).

    Args:
        probs: ``(R, R, R)`` probabilities indexed ``[x, y, z]``.
        axis: the viewing axis (1: look along +y, image axes x and z).
        opacity: opacity of a voxel of probability 1.

    Returns:
        ``(R, R, 4)`` RGBA image, rows = the last remaining axis (z, upwards in the picture).
    """
    from matplotlib import colormaps

    grid = np.moveaxis(np.asarray(probs, dtype=np.float64), axis, 0)  # depth first
    depth = grid.shape[0]
    colours = colormaps["viridis"](np.linspace(0.0, 1.0, depth))[:, :3]
    image = np.zeros((*grid.shape[1:], 3))
    transmitted = np.ones(grid.shape[1:])
    for d in range(depth):
        alpha = np.clip(opacity * grid[d], 0.0, 1.0)
        image += (transmitted * alpha)[..., None] * colours[d]
        transmitted *= 1.0 - alpha
    rgba = np.concatenate([image, (1.0 - transmitted)[..., None]], axis=-1)
    return np.transpose(rgba, (1, 0, 2))  # rows = z, columns = x
