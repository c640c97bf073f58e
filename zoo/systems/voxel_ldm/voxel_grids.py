"""Rows of occupancy grids, rendered by depth compositing: ground truth beside reconstructions,
generated samples by class."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from zoo.viz.figures import new_figure, render_voxels, save_figure


def plot_grid_rows(
    rows: Mapping[str, Sequence[np.ndarray]],
    path: str | os.PathLike,
    titles: Sequence[str] | None = None,
    title: str = "",
) -> Path:
    """One row of pictures per entry of ``rows`` (its key labels the row), each grid ``(R, R, R)``
    of probabilities or bools rendered by :func:`~zoo.viz.figures.render_voxels`
    (looking along +y; colour is depth). ``titles`` name the columns."""
    n_rows = len(rows)
    n_cols = max((len(g) for g in rows.values()), default=0)
    if n_rows == 0 or n_cols == 0:
        raise ValueError("plot_grid_rows needs at least one grid")
    fig = new_figure(1.7 * n_cols + 0.8, 1.8 * n_rows + 0.4)
    for r, (label, grids) in enumerate(rows.items()):
        for c, grid in enumerate(grids):
            ax = fig.add_subplot(n_rows, n_cols, r * n_cols + c + 1)
            ax.imshow(render_voxels(np.asarray(grid, dtype=np.float64)), origin="lower",
                      extent=(-0.5, 0.5, -0.5, 0.5))  # fmt: skip
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(label, fontsize=9)
            if r == 0 and titles is not None and c < len(titles):
                ax.set_title(titles[c], fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path, dpi=100)
