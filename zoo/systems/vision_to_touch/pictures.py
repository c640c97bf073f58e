"""Pictures of vision to touch: surface images by material type, and a material's image beside its
true and estimated tactile properties and their GASF codes."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from zoo.viz.figures import new_figure, save_figure


def _rgb(image: np.ndarray) -> np.ndarray:
    """``(3, S, S)`` uint8 or float in [0, 1] -> ``(S, S, 3)`` float for imshow."""
    a = np.asarray(image, dtype=np.float64)
    a = a / 255 if a.max() > 1.5 else a
    return np.clip(a.transpose(1, 2, 0), 0, 1)


def plot_surface_rows(
    rows: Mapping[str, Sequence[np.ndarray]], path: str | os.PathLike, title: str = ""
) -> Path:
    """One row of surface images ``(3, S, S)`` per entry of ``rows`` (its key labels it)."""
    n_cols = max((len(v) for v in rows.values()), default=0)
    if not rows or not n_cols:
        raise ValueError("plot_surface_rows needs at least one image")
    fig = new_figure(1.3 * n_cols + 0.8, 1.35 * len(rows) + 0.4)
    for r, (label, images) in enumerate(rows.items()):
        for c, image in enumerate(images):
            ax = fig.add_subplot(len(rows), n_cols, r * n_cols + c + 1)
            ax.imshow(_rgb(image), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(label, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path, dpi=100)


def plot_property_estimates(
    items: Sequence[Mapping[str, np.ndarray]],
    names: Sequence[str],
    path: str | os.PathLike,
    title: str = "",
) -> Path:
    """One row per material: its image, the GASF code of its true properties, that of the
    estimate, and the 15 properties as bars (true, grey) with the estimate (a dot each).

    Each item holds ``image (3, S, S)``, ``true (15,)``, ``estimate (15,)`` (0-100),
    ``true_code`` and ``estimate_code`` (``(S', S')`` in [-1, 1]; ``true_code`` ``None``: a
    photograph without measured properties, its panel left empty) and ``label`` (a string).
    """
    if not items:
        raise ValueError("plot_property_estimates needs at least one item")
    fig = new_figure(11, 2.0 * len(items) + 0.4)
    grid = fig.add_gridspec(len(items), 4, width_ratios=(1, 1, 1, 3.2))
    x = np.arange(len(names))
    for r, item in enumerate(items):
        panels = [
            (_rgb(item["image"]), str(item.get("label", "")), {}),
            (item["true_code"], "GASF, true", {"cmap": "RdBu_r", "vmin": -1, "vmax": 1}),
            (item["estimate_code"], "GASF, estimate", {"cmap": "RdBu_r", "vmin": -1, "vmax": 1}),
        ]
        for c, (picture, caption, style) in enumerate(panels):
            ax = fig.add_subplot(grid[r, c])
            if picture is None:
                caption = "no true properties"
            else:
                ax.imshow(picture, interpolation="nearest", **style)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(caption, fontsize=8)
        ax = fig.add_subplot(grid[r, 3])
        ax.bar(x, item["true"], color="0.75", label="true")
        ax.plot(x, item["estimate"], "o", color="tab:red", markersize=4, label="estimate")
        ax.set_ylim(0, 100)
        ax.set_xticks(x, names, fontsize=7)
        ax.tick_params(axis="y", labelsize=7)
        if r == 0:
            ax.legend(fontsize=7, loc="upper right", ncols=2)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path, dpi=100)
