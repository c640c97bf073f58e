"""Loading a trained task from its checkpoint alone, and reading a checkpoint's parts.

This module sits below the task layer (pyproject.toml's contracts): the table of required
stages (:mod:`zoo.tasks.required_stages`) loads a stage's weights or the whole stage through
it, and it knows tasks only through the ``task`` registry.
"""

from __future__ import annotations

import pickle
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from zoo.errors import RecipeError, UsageError
from zoo.recipe import Recipe
from zoo.registry import TASKS

if TYPE_CHECKING:
    from zoo.tasks.base import Task


def read_checkpoint(path: str | Path) -> dict:
    """The checkpoint's contents, read with ``weights_only=True`` (no code runs).

    Raises:
        UsageError: the file is missing, unreadable, not a zoo checkpoint, or holds objects
            that only running code could rebuild (refused, never run).
    """
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise UsageError(_unpickling_message(path, exc)) from exc
    except (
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
        or not isinstance(ckpt["zoo"].get("recipe"), str)
        or not ckpt["zoo"]["recipe"]
    ):
        raise UsageError(f"{path} is not a zoo checkpoint (it carries no recipe)")
    if not isinstance(ckpt.get("state_dict"), Mapping):
        raise UsageError(f"{path} is not a zoo checkpoint (it carries no state_dict of weights)")
    return ckpt


_REFUSED_GLOBAL = re.compile(r"GLOBAL ([\w.]+)")
_UNPICKLER_DETAIL = re.compile(r"WeightsUnpickler error:\s*(\S[^\n]*)")


def _unpickling_message(path: Path, exc: pickle.UnpicklingError) -> str:
    """One line for a checkpoint that ``weights_only`` refused (or a broken pickle), without
    torch's advice to load it with ``weights_only=False``."""
    text = str(exc)
    refused = _REFUSED_GLOBAL.search(text)
    if refused:
        return (
            f"cannot read checkpoint {path}: refused, it holds a Python object "
            f"({refused.group(1)}) that only running code could rebuild, and zoo runs no code "
            "from a checkpoint; use a checkpoint written by `zoo fit`"
        )
    detail = _UNPICKLER_DETAIL.search(text)
    if "Weights only load failed" in text:
        first = detail.group(1).strip() if detail else "not a torch checkpoint"
    else:
        first = text.strip().splitlines()[0] if text.strip() else type(exc).__name__
    return f"cannot read checkpoint {path}: damaged or not written by torch.save ({first})"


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
    if not isinstance(recipe.cfg.get("task"), Mapping):
        raise UsageError(f"{path} is not a zoo checkpoint (its recipe has no `task:` node)")
    task = TASKS.build({**recipe.cfg["task"], **(task_settings or {})}, "task")
    missing, unexpected = task.load_state_dict(ckpt["state_dict"], strict=False)
    if missing or unexpected:
        raise UsageError(
            f"{path}: weights do not fit task/{recipe.task_name} "
            f"(missing {missing[:3]}, unexpected {unexpected[:3]}); was it saved by another zoo version?"
        )
    task.restore_extras(ckpt["zoo"].get("extras") or {})
    task.recipe_yaml = ckpt["zoo"]["recipe"]
    task.run_hash = ckpt["zoo"].get("hash")
    task.seed = recipe.seed
    return task.eval()


def recipe_datamodule(task: Task) -> Any:
    """The datamodule of the recipe ``task`` was trained with (its checkpoint's), built from the
    data node; nothing is prepared until it is asked for data."""
    from zoo.registry import DATAMODULES

    return DATAMODULES.build(Recipe.from_yaml(task.recipe_yaml or "").cfg["data"], "data")


def checkpoint_key(path: str | Path) -> str:
    """``<hash>-<digest>`` of a checkpoint: its run's hash and the first 12 hex digits of the
    file's sha256 (a refit of the same recipe with other weights is another key), for caches
    of what a required stage's model produced.

    Raises:
        RecipeError: the checkpoint carries no run hash (it was not written by zoo).
    """
    import hashlib

    path = Path(path)
    saved = read_checkpoint(path).get("zoo", {})
    if not saved.get("hash"):
        raise RecipeError(f"{path} carries no recipe and hash: refit its stage with zoo")
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return f"{saved['hash']}-{digest.hexdigest()[:12]}"


def __getattr__(name: str) -> Any:
    if name == "load_submodule":  # removed in plugin API 2: say what replaced it
        from zoo.plugin_api import CHANGES

        raise CHANGES["load_submodule"].error("zoo.checkpoint")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
