"""Pictures of robot video: strips of frames (PNG) and side-by-side rollouts (GIF)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def to_uint8_images(frames: np.ndarray) -> np.ndarray:
    """Frames ``(n, C, H, W)`` (uint8, or float in [0, 1]) as ``(n, H, W, 3)`` uint8."""
    frames = np.asarray(frames)
    if frames.dtype != np.uint8:
        frames = np.clip(np.round(frames * 255), 0, 255).astype(np.uint8)
    images = frames.transpose(0, 2, 3, 1)
    if images.shape[-1] == 1:
        images = np.repeat(images, 3, axis=-1)
    return images


def write_strip(
    rows: Sequence[np.ndarray],
    labels: Sequence[str],
    path: Path,
    column_titles: Sequence[str] | None = None,
    scale: int = 2,
) -> Path:
    """A PNG of ``rows`` of frames (each ``(n, C, H, W)``), a label left of each row and
    ``column_titles`` above the columns; frames are enlarged ``scale`` times, without smoothing.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_cols = max(len(r) for r in rows)
    size = rows[0].shape[-1] * scale / 100
    fig, axes = plt.subplots(
        len(rows), n_cols, figsize=(n_cols * size + 1.6, len(rows) * size + 0.4), squeeze=False
    )
    for r, (frames, label) in enumerate(zip(rows, labels, strict=True)):
        images = to_uint8_images(frames)
        for c in range(n_cols):
            ax = axes[r, c]
            ax.set_xticks([])
            ax.set_yticks([])
            for spine in ax.spines.values():
                spine.set_visible(False)
            if c < len(images):
                ax.imshow(images[c], interpolation="nearest")
            if c == 0:
                ax.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)
            if r == 0 and column_titles is not None and c < len(column_titles):
                ax.set_title(column_titles[c], fontsize=8)
    fig.subplots_adjust(left=1.5 / (n_cols * size + 1.6), right=0.99, wspace=0.04, hspace=0.06)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")  # the column titles stay in the picture
    plt.close(fig)
    return path


def write_gif(
    columns: Sequence[np.ndarray], path: Path, fps: float = 4.0, scale: int = 2, gap: int = 2
) -> Path:
    """A GIF whose frame ``t`` puts frame ``t`` of each of ``columns`` (each ``(n, C, H, W)``,
    the same ``n``) side by side, ``gap`` white pixels apart, enlarged ``scale`` times."""
    from PIL import Image

    videos = [to_uint8_images(c) for c in columns]
    n = len(videos[0])
    if any(len(v) != n for v in videos):
        raise ValueError(f"the GIF's columns have {[len(v) for v in videos]} frames: give equal")
    height = videos[0].shape[1]
    spacer = np.full((height, gap, 3), 255, dtype=np.uint8)
    images = []
    for t in range(n):
        parts = [p for v in videos for p in (v[t], spacer)][:-1]
        joined = np.concatenate(parts, axis=1).repeat(scale, axis=0).repeat(scale, axis=1)
        images.append(Image.fromarray(joined))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path


def write_rollout(
    last: np.ndarray,
    future: np.ndarray,
    predictions: dict[str, np.ndarray],
    stem: Path,
    title: str = "",
) -> list[Path]:
    """A rollout's pictures: ``<stem>.png``, the true frames above each prediction (a column a
    step, the last past frame first), and ``<stem>.gif``, the true frames beside each
    prediction. ``last (C, H, W)``, ``future`` and each prediction ``(H, C, H', W')``, tensors or
    arrays in [0, 1]."""
    arrays = {name: _numpy(v) for name, v in predictions.items()}
    last, future = _numpy(last), _numpy(future)
    rows = [np.concatenate([last[None], future])]
    rows += [np.concatenate([last[None], v]) for v in arrays.values()]
    labels = ["ground truth", *arrays]
    columns = ["last past", *(f"t+{h + 1}" for h in range(len(future)))]
    if title:
        columns[0] = f"{title}\nlast past"
    png = write_strip(rows, labels, Path(f"{stem}.png"), column_titles=columns)
    gif = write_gif([future, *arrays.values()], Path(f"{stem}.gif"))
    return [png, gif]


def _numpy(frames) -> np.ndarray:
    return (
        frames.detach().float().cpu().numpy() if hasattr(frames, "detach") else np.asarray(frames)
    )


def plot_rollout_steps(steps: dict, path: Path) -> Path:
    """PSNR and SSIM against the rollout step, a line a row, a column of plots a split;
    ``steps[split][row] = {"psnr": [...], "ssim": [...]}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    splits = list(steps)
    fig, axes = plt.subplots(2, len(splits), figsize=(4.2 * len(splits), 6), squeeze=False)
    for c, split in enumerate(splits):
        for r, metric in enumerate(("psnr", "ssim")):
            ax = axes[r, c]
            for row, values in steps[split].items():
                ax.plot(range(1, len(values[metric]) + 1), values[metric], marker="o", label=row)
            ax.set_xlabel("rollout step")
            ax.set_ylabel(f"{metric.upper()}{' (dB)' if metric == 'psnr' else ''}")
            ax.set_title(f"{split}: {metric.upper()} per step", fontsize=9)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
