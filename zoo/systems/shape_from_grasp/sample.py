"""``zoo sample``: the shape estimate from one grasp, or the union of several, as a mesh, a
probability grid and a picture; with ``--next-touch``, the touch a policy would take next
(:mod:`zoo.systems.shape_from_grasp.active_touch`)."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from zoo.checkpoint import load as load_checkpoint
from zoo.errors import UsageError
from zoo.geometry.mesh_io import MESH_FORMATS
from zoo.geometry.meshing import grid_to_mesh
from zoo.models.multires import base_resolution_for, decode_grid_multires
from zoo.models.vae import decode_grid
from zoo.registry import SAMPLERS
from zoo.systems.shape_from_grasp.grasp_file import GraspFileError, read_grasp_file
from zoo.systems.shape_from_grasp.latent_flow import LatentFlowTask
from zoo.systems.shape_from_grasp.touch_policies import NEXT_TOUCH_POLICY, SAMPLED_POLICIES
from zoo.tasks.base import Task
from zoo.tasks.sampler import Sampler


@dataclass
class ShapeEstimate:
    probability: np.ndarray  # (R, R, R) mean occupancy over the samples, indexed [x, y, z]
    latents: np.ndarray  # (N, D) the generated latents
    contacts: np.ndarray
    normals: np.ndarray


def union_of_grasps(grasps: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Several grasp files' measurements as one grasp: their contacts, normals and free-space
    points side by side (what :mod:`zoo.systems.shape_from_grasp.touches` makes of stored touches);
    the
    fingertips and hand configuration of the first."""
    out = dict(grasps[0])
    for key in ("contacts", "normals", "free_points"):
        parts = [g[key] for g in grasps if key in g]
        if parts:
            out[key] = np.concatenate(parts).astype(np.float32)
    return out


def grasp_batch(grasp: dict[str, np.ndarray], copies: int) -> dict[str, torch.Tensor]:
    """A batch of ``copies`` identical grasps in the datamodule's layout."""
    contacts = torch.from_numpy(grasp["contacts"])
    batch = {
        "contacts": contacts,
        "normals": torch.from_numpy(grasp["normals"]),
        "contact_mask": torch.ones(len(contacts), dtype=torch.bool),
    }
    free = torch.from_numpy(np.asarray(grasp.get("free_points", np.zeros((0, 3))), np.float32))
    batch["free_points"] = free
    batch["free_mask"] = torch.ones(len(free), dtype=torch.bool)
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


def next_touch_record(
    task: LatentFlowTask, latents: torch.Tensor, policy: str = NEXT_TOUCH_POLICY
) -> dict:
    """The candidate touch (:func:`~zoo.systems.shape_from_grasp.active_touch.touch_candidates`)
    that the sampled ``policy`` (``contact``, the default: the largest mean occupancy over the
    swept region; ``active``: the largest mean ``p (1 - p)``) takes given the sampled ``latents
    (S, D)``. Its base pose (world <- hand, 4 x 4, in the object cube), its approach direction,
    the open hand configuration (18 numbers, ``zoo.systems.shape_from_grasp.hand``) and its
    score beside the best and the median of all candidates'."""
    from zoo.systems.shape_from_grasp.active_touch import (
        choose_touch,
        swept_scores,
        touch_candidates,
    )
    from zoo.systems.shape_from_grasp.hand import config_from_pose

    candidates = touch_candidates()
    scores = swept_scores(policy, task.vae.decode, latents.to(task.device), candidates).cpu()
    c = choose_touch(policy, set(), len(candidates), np.random.default_rng(0), scores)
    pose = candidates.pose(c)
    return {
        "policy": policy,
        "candidate": c,
        "candidates": len(candidates),
        "pose": pose.round(6).tolist(),
        "approach": pose[:3, 2].round(6).tolist(),
        "hand_config": config_from_pose(pose, candidates.joints).round(6).tolist(),
        "score": float(scores[c]),
        "median_score": float(scores.median()),
        "frame": "hand -> object cube; z the approach, palm centre at the origin",
    }


def load_flow_task(path: Path) -> LatentFlowTask:
    """The flow task of the checkpoint ``path`` (:func:`flow_task`)."""
    return flow_task(load_checkpoint(path), path)


def flow_task(task: Task, path: Path) -> LatentFlowTask:
    """``task`` (loaded from ``path``), refused unless it is a flow stage's.

    Raises:
        UsageError: another stage's checkpoint, naming the recipe that makes a flow one.
    """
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
        "free_points": grasp.free_points,
    }
    return {k: np.asarray(v, dtype=np.float32) for k, v in data.items()}, split.grid(index)


def sample_to_files(
    task: LatentFlowTask,
    grasp_files: list[Path] | Path | None,
    val_index: int | None,
    out: Path,
    samples: int,
    resolution: int,
    steps: int | None,
    mesh_format: str,
    dense: bool = False,
    next_touch: bool = False,
    source: Path | None = None,
    policy: str = NEXT_TOUCH_POLICY,
) -> list[Path]:
    """Write ``<stem>.<mesh_format>``, ``<stem>.npz`` and ``<stem>.png`` into ``out``; with
    ``next_touch`` also ``<stem>_next_touch.json`` (:func:`next_touch_record`, by ``policy``).

    Several ``grasp_files`` are touches of one shape: the estimate is conditioned on their
    union (:func:`union_of_grasps`), and ``<stem>`` is the first file's stem with ``+n`` for
    the ``n`` others. Every input is checked before anything is written. ``dense`` decodes
    every voxel of the grid instead of the multiresolution decode (see :func:`estimate_shape`).
    ``source`` (the checkpoint file) names the picture's title.
    """
    if isinstance(grasp_files, Path):
        grasp_files = [grasp_files]
    grasp_files = list(grasp_files or [])
    if bool(grasp_files) == (val_index is not None):
        raise UsageError("give exactly one of --grasp FILE (once per touch) or --val-index N")
    if mesh_format not in MESH_FORMATS:
        raise UsageError(f"--format must be one of {', '.join(MESH_FORMATS)}")
    if samples < 1 or resolution < 2:
        raise UsageError("--samples must be >= 1 and --resolution >= 2")
    truth = None
    if grasp_files:
        try:
            grasp = union_of_grasps([read_grasp_file(f) for f in grasp_files])
        except GraspFileError as exc:
            raise UsageError(str(exc)) from exc
        extra = f"+{len(grasp_files) - 1}" if len(grasp_files) > 1 else ""
        stem = grasp_files[0].stem + extra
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
    if next_touch:
        paths.append(out / f"{stem}_next_touch.json")
        record = next_touch_record(task, torch.from_numpy(estimate.latents), policy)
        paths[-1].write_text(json.dumps(record, indent=1) + "\n")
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
    from zoo.systems.shape_from_grasp.shape_estimates import plot_shape_estimates

    shown = {f"mean of {samples} samples": estimate.probability}
    reference = truth.astype(np.float32) if truth is not None else None
    paths.append(
        plot_shape_estimates(
            reference,
            shown,
            estimate.contacts,
            estimate.normals,
            out / f"{stem}.png",
            title=f"{stem} from {source.name}" if source else stem,
        )
    )
    return paths


@SAMPLERS.register("latent_flow")
class ShapeSampler(Sampler):
    """``zoo sample`` of a flow checkpoint: the shape estimate from ``--grasp`` files (the union
    of several touches) or from grasp 0 of val shape ``--val-index``, as a mesh, the probability
    grid and a picture; with ``--next-touch``, the touch the ``--policy`` would take next."""

    summary = "a shape estimated from one grasp, or from the union of several touches"
    tiny_arguments = ("--val-index", "0", "--samples", "2", "--resolution", "16")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        source = parser.add_mutually_exclusive_group()
        source.add_argument(
            "--grasp",
            type=Path,
            action="append",
            help="grasp file (.json or .npz, docs/DATA.md); once per touch of the same shape "
            "for the estimate from their union",
        )
        source.add_argument("--val-index", type=int, help="use grasp 0 of this val shape")
        parser.add_argument("--samples", type=int, default=8, help="latents sampled and averaged")
        parser.add_argument(
            "--resolution", type=int, default=64, help="voxels per side of the grid"
        )
        parser.add_argument("--steps", type=int, help="sampler steps (default: the model's)")
        parser.add_argument(
            "--format", default="ply", choices=MESH_FORMATS, help="mesh file format"
        )
        parser.add_argument(
            "--dense",
            action="store_true",
            help="decode every voxel (default: coarse grid refined near the surface)",
        )
        parser.add_argument(
            "--next-touch",
            action="store_true",
            help="also name the touch the --policy would take next (<stem>_next_touch.json)",
        )
        parser.add_argument(
            "--policy",
            default=NEXT_TOUCH_POLICY,
            choices=SAMPLED_POLICIES,
            help="--next-touch: contact (the touch expected to meet the most of the object; "
            "chosen on val) or active (the most doubted swept region)",
        )

    def sample(self, task: LatentFlowTask, args: argparse.Namespace) -> list[Path]:
        paths = sample_to_files(
            flow_task(task, args.checkpoint),
            args.grasp,
            args.val_index,
            args.out,
            args.samples,
            args.resolution,
            args.steps,
            args.format,
            dense=args.dense,
            next_touch=args.next_touch,
            source=args.checkpoint,
            policy=args.policy,
        )
        for path in paths:
            if path.name.endswith("_next_touch.json"):
                record = json.loads(path.read_text())
                approach = ", ".join(f"{v:+.2f}" for v in record["approach"])
                print(f"next touch ({record['policy']}): candidate {record['candidate']} of "
                      f"{record['candidates']}, approach ({approach}), score {record['score']:.3f} "
                      f"(median {record['median_score']:.3f})")  # fmt: skip
        return paths
