"""Pictures of a VAE's latent space: decoded interpolations (the paper's Fig. 3) and a t-SNE
of latents coloured by shape family."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from zoo.viz.figures import new_figure, render_voxels, save_figure


def plot_interpolation(
    grids: Sequence[np.ndarray], alphas: Sequence[float], path: str | os.PathLike, title: str = ""
) -> Path:
    """Decoded grids of a latent interpolation in one row, rendered by :func:`render_voxels`.

    Args:
        grids: ``(R, R, R)`` probabilities, one per interpolation weight.
        alphas: the weights (0: the first shape, 1: the second).
        path: PNG to write.
    """
    fig = new_figure(1.9 * len(grids), 2.3)
    for i, (grid, alpha) in enumerate(zip(grids, alphas, strict=True)):
        ax = fig.add_subplot(1, len(grids), i + 1)
        ax.imshow(render_voxels(grid), origin="lower", extent=(-0.5, 0.5, -0.5, 0.5))
        ax.set_title(f"α = {alpha:.2f}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path, dpi=100)


def tsne_2d(latents: np.ndarray, seed: int = 0) -> np.ndarray:
    """scikit-learn's t-SNE of ``latents (N, D)`` to ``(N, 2)`` (perplexity capped for small N)."""
    from sklearn.manifold import TSNE
    from threadpoolctl import threadpool_limits

    n = len(latents)
    if n < 3:
        raise ValueError(f"t-SNE needs at least 3 latents, got {n}")
    perplexity = float(min(30, max(1, (n - 1) // 3)))
    tsne = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed)
    # one thread: beside torch's thread pool, OpenMP's busy-waiting makes it 100x slower
    with threadpool_limits(limits=1):
        return tsne.fit_transform(np.asarray(latents, dtype=np.float64))


def plot_tsne(
    points: np.ndarray, labels: Sequence[str], path: str | os.PathLike, title: str = ""
) -> Path:
    """A scatter of 2-D embeddings ``(N, 2)`` coloured by ``labels`` (one per point)."""
    from matplotlib import colormaps

    fig = new_figure(5.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    names = list(dict.fromkeys(labels))
    palette = colormaps["tab10"]
    labels = np.asarray(labels)
    for i, name in enumerate(names):
        sel = labels == name
        ax.scatter(*points[sel].T, s=8, color=palette(i % 10), label=name)
    ax.legend(fontsize=8, markerscale=1.5)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path, dpi=100)
