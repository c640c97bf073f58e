"""Loading a trained task from its checkpoint alone."""

from __future__ import annotations

import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from zoo.errors import UsageError
from zoo.recipe import Recipe
from zoo.registry import TASKS
from zoo.tasks.base import Task


def read_checkpoint(path: str | Path) -> dict:
    """The checkpoint's contents, read with ``weights_only=True`` (no code runs)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except (
        pickle.UnpicklingError,
        RuntimeError,
        zipfile.BadZipFile,
        EOFError,
        OSError,
        ValueError,
    ) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UsageError(f"cannot read checkpoint {path}: {first}") from exc
    if (
        not isinstance(ckpt, dict)
        or not isinstance(ckpt.get("zoo"), dict)
        or not ckpt["zoo"].get("recipe")
    ):
        raise UsageError(f"{path} is not a zoo checkpoint (it carries no recipe)")
    return ckpt


def load(path: str | Path, task_settings: Mapping[str, Any] | None = None) -> Task:
    """Rebuild the trained task of a zoo checkpoint, in eval mode on the CPU.

    The checkpoint carries its resolved recipe, so nothing else is needed; a stage that uses
    another (a flow model and its frozen VAE) carries that one's weights too.

    Args:
        path: the checkpoint.
        task_settings: task arguments to change before the weights are loaded, e.g.
            ``{"sample_steps": 5}`` to evaluate with fewer sampler steps; checked against the
            task's signature like the recipe itself. Settings that change the weights' shapes
            fail to load.

    Example:
        >>> task = zoo.load(".zoo/runs/vae_occupancy/<hash>/checkpoints/best.ckpt")  # doctest: +SKIP
        >>> mu, logvar = task.vae.encode(points, occ)  # doctest: +SKIP
    """
    ckpt = read_checkpoint(path)
    recipe = Recipe.from_yaml(ckpt["zoo"]["recipe"])
    task = TASKS.build({**recipe.cfg["task"], **(task_settings or {})}, "task")
    missing, unexpected = task.load_state_dict(ckpt["state_dict"], strict=False)
    if missing or unexpected:
        raise UsageError(
            f"{path}: weights do not fit task/{recipe.task_name} "
            f"(missing {missing[:3]}, unexpected {unexpected[:3]}); was it saved by another zoo version?"
        )
    task.recipe_yaml = ckpt["zoo"]["recipe"]
    task.run_hash = ckpt["zoo"].get("hash")
    return task.eval()
