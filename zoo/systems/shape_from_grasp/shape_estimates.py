"""Ground truth beside shape estimates: XZ slices of occupancy and meshes with the contacts."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from zoo.geometry.meshing import grid_to_mesh
from zoo.viz.figures import cube_axes, draw_contacts, draw_mesh, new_figure, save_figure


def plot_shape_estimates(
    truth: np.ndarray | None,
    estimates: Mapping[str, np.ndarray],
    contacts: np.ndarray,
    normals: np.ndarray,
    path: str | os.PathLike,
    title: str = "",
) -> Path:
    """One column per grid (truth first): the XZ slice through the cube's centre (occupancy
    probability, the paper's Fig. 5 style) above the marching-cubes mesh with the grasp's
    contacts (pink) and normals (blue).

    Args:
        truth: ``(R, R, R)`` true occupancy, indexed ``[x, y, z]`` (``None``: unknown).
        estimates: name -> ``(R, R, R)`` estimated probabilities.
        contacts: ``(K, 3)`` contact points; normals: ``(K, 3)``.
        path: PNG to write (folders are created).
        title: figure title.

    Returns:
        The PNG's path.
    """
    grids = {} if truth is None else {"ground truth": np.asarray(truth, dtype=np.float32)}
    grids.update({k: np.asarray(v, dtype=np.float32) for k, v in estimates.items()})
    cols = len(grids)
    fig = new_figure(2.6 * cols, 5.4)
    for c, (name, grid) in enumerate(grids.items()):
        R = grid.shape[0]
        ax = fig.add_subplot(2, cols, c + 1)
        ax.imshow(
            grid[:, R // 2, :].T,
            origin="lower",
            extent=(-0.5, 0.5, -0.5, 0.5),
            vmin=0,
            vmax=1,
            cmap="viridis",
        )
        near = np.abs(contacts[:, 1] - ((R // 2 + 0.5) / R - 0.5)) < 1.0 / R  # in the slice
        ax.scatter(contacts[near, 0], contacts[near, 2], s=8, color="hotpink")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax3 = fig.add_subplot(2, cols, cols + c + 1, projection="3d")
        mesh = grid_to_mesh(grid)
        if mesh is not None:
            draw_mesh(ax3, mesh, alpha=0.5)
        draw_contacts(ax3, contacts, normals, size=8)
        cube_axes(ax3)
    if title:
        fig.suptitle(title + "  (top: XZ slice at y = 0; bottom: mesh with contacts)", fontsize=9)
    return save_figure(fig, path, dpi=100)
