"""``zoo sample`` for a voxel latent diffusion checkpoint: samples of a class (or unconditional)
as meshes, probability grids and a picture."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from zoo.errors import UsageError
from zoo.geometry.meshing import grid_to_mesh
from zoo.tasks.voxels import VoxelLDMTask, sample_grids

MESH_FORMATS = ("ply", "obj")


def sample_voxels_to_files(
    task: VoxelLDMTask,
    checkpoint: Path,
    class_name: str | None,
    guidance: float | None,
    samples: int,
    steps: int | None,
    out: Path,
    mesh_format: str = "ply",
    seed: int = 0,
) -> list[Path]:
    """Write ``<stem>_<i>.<mesh_format>`` (the 0.5 level set of each sample), ``<stem>.npz``
    (``probability (n, R, R, R)``) and ``<stem>.png`` into ``out``; ``stem`` is the class or
    ``unconditional``. Every input is checked before anything is written.

    Raises:
        UsageError: a negative guidance scale, an unknown or held-out class (the message lists
            the classes), a class for an unconditional model, a model not trained for guidance
            asked for a scale other than 1, or ``samples`` < 1.
    """
    if samples < 1:
        raise UsageError(f"--samples must be >= 1, got {samples}")
    if steps is not None and steps < 1:
        raise UsageError(f"--steps must be >= 1, got {steps}")
    if guidance is not None and guidance < 0:
        raise UsageError(
            f"--guidance must be >= 0 (1: conditional, 0: unconditional), got {guidance}"
        )
    if mesh_format not in MESH_FORMATS:
        raise UsageError(f"--format must be one of {', '.join(MESH_FORMATS)}")
    if class_name is not None and not task.conditional:
        raise UsageError(f"{checkpoint} is an unconditional model: leave out --class")
    if class_name is None and task.conditional and task.null is None:
        raise UsageError(
            f"{checkpoint} was trained without p_uncond, so it has no unconditional model: give "
            f"--class (one of {', '.join(task.trained_classes)})"
        )
    if class_name is None and task.conditional and guidance not in (None, 0):
        raise UsageError(f"--guidance {guidance} guides towards a class: give --class too")
    if guidance not in (None, 1) and task.null is None:
        raise UsageError(
            f"{checkpoint} was not trained for guidance (p_uncond 0): leave out --guidance"
        )
    label = None if class_name is None else task.class_index(class_name)
    probs = sample_grids(task, samples, label=label, guidance=guidance, steps=steps, seed=seed)
    stem = class_name or "unconditional"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, grid in enumerate(probs):
        mesh = grid_to_mesh(grid)
        if mesh is not None:
            paths.append(out / f"{stem}_{i}.{mesh_format}")
            mesh.export(paths[-1])
    paths.append(out / f"{stem}.npz")
    np.savez_compressed(paths[-1], probability=probs.astype(np.float32))
    from zoo.viz.voxel_grids import plot_grid_rows

    scale = task.guidance_scale if guidance is None else guidance
    label_text = f"class {class_name}, guidance {scale:g}" if class_name else "unconditional"
    paths.append(
        plot_grid_rows(
            {stem: list(probs)},
            out / f"{stem}.png",
            titles=[f"sample {i}" for i in range(samples)],
            title=f"{label_text}, from {checkpoint.name}",
        )  # fmt: skip
    )
    return paths
