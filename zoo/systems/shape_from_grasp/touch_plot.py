"""The touch experiment's plot: IoU and Chamfer distance against the number of touches."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from zoo.viz.figures import new_figure, save_figure

_STYLE = {
    ("active", "model"): ("tab:red", "-", "active, model"),
    ("contact", "model"): ("tab:purple", "-", "contact, model"),
    ("random", "model"): ("tab:blue", "-", "random, model"),
    ("active", "retrieval"): ("tab:red", ":", "active, retrieval"),
    ("contact", "retrieval"): ("tab:purple", ":", "contact, retrieval"),
    ("random", "retrieval"): ("tab:blue", ":", "random, retrieval"),
    ("active", "retrieval_vae"): ("tab:green", ":", "active, retrieval through the VAE"),
    ("contact", "retrieval_vae"): ("tab:olive", ":", "contact, retrieval through the VAE"),
    ("active", "model_unrefined"): ("tab:red", "--", "active, model before refinement"),
    ("contact", "model_unrefined"): ("tab:purple", "--", "contact, model before refinement"),
    ("random", "model_unrefined"): ("tab:blue", "--", "random, model before refinement"),
    ("oracle", "model"): ("black", "-", "oracle policy, model (its shapes)"),
}


def plot_touches(record: dict[str, Any], path: Path) -> Path:
    """One column per split, IoU (higher is better) above Chamfer (lower is better), a line per
    policy and estimate of ``record``
    (:func:`zoo.systems.shape_from_grasp.touch_experiment.TouchExperiment.record`)."""
    splits = list(record["shapes"])
    fig = new_figure(4.0 * len(splits), 6.0)
    axes = fig.subplots(2, len(splits), squeeze=False)
    for col, split in enumerate(splits):
        for (policy, name), (color, style, label) in _STYLE.items():
            if name not in record.get("estimates", ("model", "retrieval")):
                continue
            cells = sorted(
                (v for v in record["values"]
                 if (v["split"], v["policy"], v["estimate"]) == (split, policy, name)),
                key=lambda v: v["touches"],
            )  # fmt: skip
            ks = [v["touches"] for v in cells]
            for row, metric in enumerate(("iou", "chamfer")):
                if cells:
                    axes[row, col].plot(ks, [v[metric] for v in cells], style, color=color,
                                        marker="o", label=label)  # fmt: skip
        ceiling = [v for v in record["values"]
                   if (v["split"], v["policy"]) == (split, "ceiling")]  # fmt: skip
        for row, metric in enumerate(("iou", "chamfer")):
            for v in ceiling:
                axes[row, col].axhline(v[metric], color="grey", linestyle="-.",
                                       label="the VAE's reconstruction (ceiling)")  # fmt: skip
        axes[0, col].set_title(f"{split} ({record['shapes'][split]} shapes)")
        axes[0, col].set_ylabel("IoU ↑")
        axes[1, col].set_ylabel("Chamfer ↓")
        axes[1, col].set_xlabel("touches")
        for row in range(2):
            axes[row, col].grid(alpha=0.3)
            axes[row, col].set_xticks(range(1, record["settings"]["touches"] + 1))
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
