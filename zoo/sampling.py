"""``zoo sample``: the shape estimate from one grasp as a mesh, a probability grid and a picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from zoo.errors import UsageError
from zoo.geometry.grasp_file import GraspFileError, read_grasp_file
from zoo.geometry.meshing import grid_to_mesh
from zoo.models.multires import base_resolution_for, decode_grid_multires
from zoo.models.vae import decode_grid
from zoo.tasks.grasps import LatentFlowTask

MESH_FORMATS = ("ply", "obj")


@dataclass
class ShapeEstimate:
    probability: np.ndarray  # (R, R, R) mean occupancy over the samples, indexed [x, y, z]
    latents: np.ndarray  # (N, D) the generated latents
    contacts: np.ndarray
    normals: np.ndarray


def grasp_batch(grasp: dict[str, np.ndarray], copies: int) -> dict[str, torch.Tensor]:
    """A batch of ``copies`` identical grasps in the datamodule's layout."""
    contacts = torch.from_numpy(grasp["contacts"])
    batch = {
        "contacts": contacts,
        "normals": torch.from_numpy(grasp["normals"]),
        "contact_mask": torch.ones(len(contacts), dtype=torch.bool),
    }
    if "fingertips" in grasp:
        batch["fingertips"] = torch.from_numpy(grasp["fingertips"])
    if "hand_config" in grasp:
        batch["hand_config"] = torch.from_numpy(grasp["hand_config"])
    return {k: v[None].expand(copies, *v.shape).contiguous() for k, v in batch.items()}


@torch.no_grad()
def estimate_shape(
    task: LatentFlowTask,
    grasp: dict[str, np.ndarray],
    samples: int,
    resolution: int,
    steps: int | None = None,
    dense: bool = False,
) -> ShapeEstimate:
    """Mean decoded occupancy of ``samples`` generated latents for one grasp.

    By default the grid is decoded at multiple resolutions (:func:`decode_grid_multires`, from
    the base nearest 16^3, refined near the mean's 0.5 level set, where the mesh is); ``dense``
    decodes every voxel of every sample instead (:func:`decode_grid`).
    """
    z = task.generate(grasp_batch(grasp, samples), steps)
    if dense:
        probs = torch.stack([decode_grid(task.vae, zi[None], resolution)[0] for zi in z]).mean(0)
    else:
        base = base_resolution_for(resolution)
        probs = decode_grid_multires(task.vae, z, resolution, base, reduce="mean")[0]
    return ShapeEstimate(probs.numpy(), z.numpy(), grasp["contacts"], grasp["normals"])


def load_flow_task(path: Path) -> LatentFlowTask:
    from zoo.checkpoint import load

    task = load(path)
    if not isinstance(task, LatentFlowTask):
        raise UsageError(
            f"{path} is a {task.stage} checkpoint; zoo sample needs a flow checkpoint "
            "(e.g. from recipes/cond_fm_contacts.yaml)"
        )
    return task


def val_grasp(task: LatentFlowTask, index: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Grasp 0 of val shape ``index`` from the checkpoint's own dataset, and its true grid."""
    from zoo.recipe import Recipe
    from zoo.registry import DATAMODULES

    recipe = Recipe.from_yaml(task.recipe_yaml or "")
    datamodule = DATAMODULES.build(recipe.cfg["data"], "data")
    datamodule.setup()
    split = datamodule.splits["val"]
    if not 0 <= index < len(split):
        raise UsageError(
            f"--val-index {index} is out of range: the val split has {len(split)} shapes"
        )
    grasp = split.grasp(index, int(np.flatnonzero(split.arrays["grasp_mask"][index])[0]))
    data = {
        "contacts": grasp.contacts,
        "normals": grasp.normals,
        "fingertips": grasp.fingertip_pos,
        "hand_config": grasp.hand_config,
    }
    return {k: np.asarray(v, dtype=np.float32) for k, v in data.items()}, split.grid(index)


def sample_to_files(
    checkpoint: Path,
    grasp_file: Path | None,
    val_index: int | None,
    out: Path,
    samples: int,
    resolution: int,
    steps: int | None,
    mesh_format: str,
    dense: bool = False,
) -> list[Path]:
    """Write ``<stem>.<mesh_format>``, ``<stem>.npz`` and ``<stem>.png`` into ``out``.

    Every input is checked before anything is written. ``dense`` decodes every voxel of the
    grid instead of the multiresolution decode (see :func:`estimate_shape`).
    """
    if (grasp_file is None) == (val_index is None):
        raise UsageError("give exactly one of --grasp FILE or --val-index N")
    if mesh_format not in MESH_FORMATS:
        raise UsageError(f"--format must be one of {', '.join(MESH_FORMATS)}")
    if samples < 1 or resolution < 2:
        raise UsageError("--samples must be >= 1 and --resolution >= 2")
    task = load_flow_task(checkpoint)
    truth = None
    if grasp_file is not None:
        try:
            grasp = read_grasp_file(grasp_file)
        except GraspFileError as exc:
            raise UsageError(str(exc)) from exc
        stem = grasp_file.stem
    else:
        grasp, truth = val_grasp(task, val_index)
        stem = f"val_{val_index:04d}"
    n_points = getattr(task.conditioner, "n_points", None)  # the VAE encoders' point set
    if n_points is not None:
        limit = n_points // (2 if task.conditioner.normals else 1)
        if len(grasp["contacts"]) > limit:
            raise UsageError(
                f"{len(grasp['contacts'])} contacts; this model encodes at most {limit}"
            )
    estimate = estimate_shape(task, grasp, samples, resolution, steps, dense)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    mesh = grid_to_mesh(estimate.probability)
    if mesh is not None:
        paths.append(out / f"{stem}.{mesh_format}")
        mesh.export(paths[-1])
    paths.append(out / f"{stem}.npz")
    np.savez_compressed(
        paths[-1],
        probability=estimate.probability.astype(np.float32),
        latents=estimate.latents,
        contacts=estimate.contacts,
        normals=estimate.normals,
    )
    from zoo.viz.shape_estimates import plot_shape_estimates

    shown = {f"mean of {samples} samples": estimate.probability}
    reference = truth.astype(np.float32) if truth is not None else None
    paths.append(
        plot_shape_estimates(
            reference,
            shown,
            estimate.contacts,
            estimate.normals,
            out / f"{stem}.png",
            title=f"{stem} from {checkpoint.name}",
        )
    )
    return paths
