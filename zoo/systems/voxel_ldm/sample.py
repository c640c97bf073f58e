"""``zoo sample`` for a voxel latent diffusion checkpoint: samples of a class, a prompt or
views (or unconditional ones) as meshes, probability grids and a picture."""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from zoo.errors import UsageError
from zoo.geometry.mesh_io import MESH_FORMATS
from zoo.geometry.meshing import grid_to_mesh
from zoo.geometry.prompts import tokenize
from zoo.registry import SAMPLERS
from zoo.systems.voxel_ldm import VoxelLDMTask, sample_grids
from zoo.systems.voxel_ldm.views import VIEW_RESOLUTION, read_view_png
from zoo.tasks.sampler import Sampler

#: the command-line option that gives each condition kind
OPTIONS = {"class": "--class", "text": "--prompt", "image": "--image"}


@dataclass
class SampleCondition:
    """What the samples are conditioned on: the conditioner's inputs (``None``:
    unconditional), the files' stem, how the picture names it, and notes for the user (unknown
    words)."""

    inputs: dict[str, torch.Tensor] | None
    stem: str
    label: str
    notes: list[str]


def sample_condition(
    task: VoxelLDMTask,
    checkpoint: Path,
    class_name: str | None = None,
    prompt: str | None = None,
    images: Sequence[Path] = (),
) -> SampleCondition:
    """The condition the command line asks for, checked against what the model reads.

    Raises:
        UsageError: a condition the model does not read (naming the option it does read), an
            unknown or held-out class, a prompt of no or too many words, images of another
            size or count than the model's views.
    """
    given = {
        kind: value
        for kind, value in (("class", class_name), ("text", prompt), ("image", images or None))
        if value is not None
    }
    kind = task.condition_kind
    if len(given) > 1:
        raise UsageError(f"give one of {', '.join(OPTIONS[k] for k in given)}, not several")
    if given and not task.conditional:
        raise UsageError(
            f"{checkpoint} is an unconditional model: leave out {OPTIONS[next(iter(given))]}"
        )
    if given and next(iter(given)) != kind:
        raise UsageError(
            f"{checkpoint} is conditioned on a {kind}: give {OPTIONS[kind]}, not "
            f"{OPTIONS[next(iter(given))]}"
        )
    if not given:
        return SampleCondition(None, "unconditional", "unconditional", [])
    if kind == "class":
        label = task.class_index(class_name)
        return SampleCondition(
            {"family": torch.tensor([label])}, class_name, f"class {class_name}", []
        )
    if kind == "text":
        try:
            ids, unknown = tokenize(prompt)
        except ValueError as exc:
            raise UsageError(f"--prompt: {exc}") from exc
        notes = (
            [f"not in the prompt grammar's words, sampled as <unk>: {', '.join(unknown)}"]
            if unknown
            else []
        )
        stem = "_".join(re.findall(r"[a-z]+", prompt.lower()))[:60]
        return SampleCondition({"prompt": torch.from_numpy(ids)[None]}, stem, repr(prompt), notes)
    chosen = task.chosen_views
    if len(images) != len(chosen):
        raise UsageError(
            f"{checkpoint} reads {len(chosen)} view(s) (views {list(chosen)}); give --image "
            f"{len(chosen)} time(s), in that order, got {len(images)}"
        )
    views = torch.zeros(1, max(chosen) + 1, 4, VIEW_RESOLUTION, VIEW_RESOLUTION)
    for view, path in zip(chosen, images, strict=True):
        views[0, view] = torch.from_numpy(read_view_png(path, view))
    stem = Path(images[0]).stem
    return SampleCondition({"views": views}, stem, f"views {', '.join(map(str, images))}", [])


def sample_voxels_to_files(
    task: VoxelLDMTask,
    checkpoint: Path,
    condition: SampleCondition,
    guidance: float | None,
    samples: int,
    steps: int | None,
    out: Path,
    mesh_format: str = "ply",
    seed: int = 0,
) -> list[Path]:
    """Write ``<stem>_<i>.<mesh_format>`` (the 0.5 level set of each sample), ``<stem>.npz``
    (``probability (n, R, R, R)``) and ``<stem>.png`` into ``out``; ``stem`` is the
    condition's (:func:`sample_condition`). Every input is checked before anything is written.

    Raises:
        UsageError: a negative guidance scale, a conditional model without a condition that was
            not trained for guidance, guidance without a condition, a model not trained for
            guidance asked for a scale other than 1, or ``samples`` < 1.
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
    option = OPTIONS.get(task.condition_kind or "", "")
    if condition.inputs is None and task.conditional and task.null is None:
        raise UsageError(
            f"{checkpoint} was trained without p_uncond, so it has no unconditional model: give "
            f"{option}"
            + (f" (one of {', '.join(task.trained_classes)})" if option == "--class" else "")
        )
    if condition.inputs is None and task.conditional and guidance not in (None, 0):
        raise UsageError(f"--guidance {guidance} guides towards a condition: give {option} too")
    if guidance not in (None, 1) and task.null is None:
        raise UsageError(
            f"{checkpoint} was not trained for guidance (p_uncond 0): leave out --guidance"
        )
    probs = sample_grids(task, samples, condition.inputs, guidance=guidance, steps=steps, seed=seed)
    stem = condition.stem
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, grid in enumerate(probs):
        mesh = grid_to_mesh(grid)
        if mesh is not None:
            paths.append(out / f"{stem}_{i}.{mesh_format}")
            mesh.export(paths[-1])
    paths.append(out / f"{stem}.npz")
    np.savez_compressed(paths[-1], probability=probs.astype(np.float32))
    from zoo.systems.voxel_ldm.voxel_grids import plot_grid_rows

    scale = task.guidance_scale if guidance is None else guidance
    label_text = (
        f"{condition.label}, guidance {scale:g}"
        if condition.inputs is not None
        else "unconditional"
    )
    paths.append(
        plot_grid_rows(
            {stem: list(probs)},
            out / f"{stem}.png",
            titles=[f"sample {i}" for i in range(samples)],
            title=f"{label_text}, from {checkpoint.name}",
        )  # fmt: skip
    )
    return paths


@SAMPLERS.register("voxel_ldm")
class VoxelSampler(Sampler):
    """``zoo sample`` of a voxel LDM checkpoint: ``--samples`` shapes of ``--class``, of
    ``--prompt`` or of ``--image`` views (unconditional ones without), as meshes, probability
    grids and a picture."""

    summary = "shapes of a class, a prompt or views (unconditional without), as meshes"
    tiny_arguments = ("--samples", "2", "--steps", "2")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--class", dest="class_name", help="the class to sample (default: unconditional)"
        )
        parser.add_argument("--prompt", help='(text) the prompt, e.g. "a tall narrow bottle"')
        parser.add_argument(
            "--image",
            type=Path,
            action="append",
            default=[],
            help="(image) a 64x64 view, an RGBA depth+normal PNG or a depth PNG; once per view "
            "the model reads",
        )
        parser.add_argument("--guidance", type=float, help="guidance scale (default: the model's)")
        parser.add_argument("--seed", type=int, default=0, help="seed of the samples")
        parser.add_argument("--samples", type=int, default=8, help="shapes")
        parser.add_argument("--steps", type=int, help="sampler steps (default: the model's)")
        parser.add_argument(
            "--format", default="ply", choices=MESH_FORMATS, help="mesh file format"
        )

    def sample(self, task: VoxelLDMTask, args: argparse.Namespace) -> list[Path]:
        condition = sample_condition(
            task, args.checkpoint, args.class_name, args.prompt, args.image
        )
        for note in condition.notes:
            print(f"note: {note}")
        return sample_voxels_to_files(
            task, args.checkpoint, condition, args.guidance, args.samples, args.steps,
            args.out, args.format, args.seed,
        )  # fmt: skip
