"""The stages a task requires, as a table: one :class:`RequiredStage` row per thing it takes.

A task lists its rows in :meth:`zoo.tasks.Task.required_stages` (they may depend on its
settings: ``compare_with``, ``classifier_stage``, ...). The shared task layer does the rest,
the same way for every task:

- when a recipe is composed, a row whose stage is not under the recipe's ``requires:`` is
  refused with the row's ``missing`` text (:func:`check_present`);
- before training, each row's stage checkpoint is checked to hold the expected task class and
  what the row names is loaded into the task (:func:`take`): a submodule's weights, the whole
  trained task, or only the checkpoint's path (for a dataset derived from it);
- rows marked ``evaluation`` are loaded again when ``zoo eval`` rebuilds a checkpoint.

Example (a latent model over a frozen VAE, compared with another stage)::

    def required_stages(self) -> list[RequiredStage]:
        return [
            RequiredStage("vae", VAETask, "weights", into="vae", prefix="vae."),
            *(RequiredStage(s, type(self), "task", into="compared", key=s, evaluation=True)
              for s in self.compare_with),
        ]
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import torch

from zoo.checkpoint import load, read_checkpoint
from zoo.errors import RecipeError
from zoo.recipe import Recipe
from zoo.registry import TASKS

if TYPE_CHECKING:
    from zoo.tasks.base import Task

#: what a row takes of its stage
Load = Literal["weights", "task", "checkpoint"]


@dataclass(frozen=True)
class RequiredStage:
    """One row of a task's table of required stages.

    Attributes:
        stage: its name under the recipe's ``requires:``.
        task: the task class that stage must be (a subclass passes), checked on its checkpoint.
        load: what this task takes of it:

            - ``"weights"``: the weights under ``prefix`` in its checkpoint, loaded into the
              submodule ``into`` (``""``: the task itself), or handed to that submodule's method
              ``loader(state, source)`` where they need converting (an encoder of other input
              channels);
            - ``"task"``: the whole trained task, rebuilt from its checkpoint and put at
              ``into`` (``into[key]`` for a dict of them), or only its submodule ``part``;
            - ``"checkpoint"``: only the checkpoint's path, kept in ``required_checkpoints``
              for what the task makes of it later (a dataset derived from that stage).
        into: the attribute that receives it (unused for ``"checkpoint"``).
        key: a key of the dict attribute ``into`` (a compared stage, by name).
        prefix: the prefix of the weights in the stage's checkpoint (``"vae."``).
        loader: a method of the submodule ``into`` that takes ``(state, source)`` instead of
            ``load_state_dict``.
        part: for ``"task"``, the submodule of the loaded task to keep (``"evaluator"``).
        frozen: kept in eval mode without gradients (a frozen autoencoder, a compared model)
            rather than fine-tuned (a warm start).
        evaluation: needed again to evaluate this stage's checkpoint (a compared model's row);
            otherwise the checkpoint carries what it took.
        missing: the error for a recipe that lacks the stage: how to add it (or switch the
            setting that asks for it off).
    """

    stage: str
    task: type
    load: Load
    into: str = ""
    key: str | None = None
    prefix: str = ""
    loader: str | None = None
    part: str | None = None
    frozen: bool = True
    evaluation: bool = False
    missing: str = ""

    def __post_init__(self) -> None:
        if self.load not in ("weights", "task", "checkpoint"):
            raise ValueError(
                f"RequiredStage({self.stage!r}).load is {self.load!r}; "
                "use 'weights', 'task' or 'checkpoint'"
            )
        if self.load == "task" and not self.into:
            raise ValueError(f"RequiredStage({self.stage!r}) loads a task: name its `into`")


def check_present(task: Task, stages: set[str]) -> None:
    """Raise :class:`~zoo.errors.RecipeError` for the first row of ``task``'s table whose
    stage is not among ``stages`` (those under the recipe's ``requires:``)."""
    for row in task.required_stages():
        if row.stage not in stages:
            hint = row.missing or f"add `requires: {{{row.stage}: <recipe>}}`"
            raise RecipeError(
                f"{type(task).__name__} requires the stage {row.stage!r} "
                f"(a {row.task.__name__}), which is not under requires:; {hint}"
            )


def take(task: Task, rows: list[RequiredStage], checkpoints: Mapping[str, Path]) -> None:
    """Check each row's checkpoint and load what it names into ``task``."""
    for row in rows:
        if row.stage not in checkpoints:
            raise RecipeError(
                f"{type(task).__name__} requires the stage {row.stage!r}; no checkpoint of it "
                f"was given (only {sorted(checkpoints)})"
            )
        path = Path(checkpoints[row.stage])
        if row.load == "task":
            _take_task(task, row, path)
        else:
            _check_class(row, path)
            if row.load == "weights":
                _take_weights(task, row, path)


def _check_class(row: RequiredStage, path: Path) -> None:
    recipe = Recipe.from_yaml(read_checkpoint(path)["zoo"]["recipe"])
    found = TASKS.get(recipe.task_name)
    if not (isinstance(found, type) and issubclass(found, row.task)):
        name = getattr(found, "__name__", str(found))
        raise RecipeError(_wrong_class(row, path, name))


def _wrong_class(row: RequiredStage, path: Path, found: str) -> str:
    return (
        f"requires.{row.stage} ({path}) is a {found} stage, not a {row.task.__name__}; "
        f"point requires.{row.stage} at a recipe of that task"
    )


def _take_task(task: Task, row: RequiredStage, path: Path) -> None:
    other = load(path)
    if not isinstance(other, row.task):
        raise RecipeError(_wrong_class(row, path, type(other).__name__))
    value: torch.nn.Module = getattr(other, row.part) if row.part else other
    if row.frozen:
        value.eval().requires_grad_(False)
    if row.key is None:
        setattr(task, row.into, value)
    else:
        getattr(task, row.into)[row.key] = value


def _take_weights(task: Task, row: RequiredStage, path: Path) -> None:
    target = task.get_submodule(row.into)
    saved = read_checkpoint(path)["state_dict"]
    state = {k[len(row.prefix) :]: v for k, v in saved.items() if k.startswith(row.prefix)}
    if not state:
        raise RecipeError(
            f"requires.{row.stage} ({path}) holds no weights under {row.prefix!r} for "
            f"{row.into or 'the task'}"
        )
    if row.loader:
        getattr(target, row.loader)(state, str(path))
    else:
        own = target.state_dict()
        differ = [k for k in own if k not in state or state[k].shape != own[k].shape]
        if differ:
            raise RecipeError(
                f"requires.{row.stage} ({path}): its weights under {row.prefix!r} do not fit "
                f"{row.into or 'this task'} (first difference: {differ[0]!r}); the two stages "
                "must share the network's recipe nodes"
            )
        target.load_state_dict({k: state[k] for k in own})
    if row.frozen:
        target.eval().requires_grad_(False)


__all__ = ["Load", "RequiredStage", "check_present", "take"]
