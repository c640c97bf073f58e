"""Pictures of an evaluation, through one path for every task.

A task says what to draw in :meth:`zoo.tasks.Task.draw_pictures` (it writes the files into the
folder it is given and returns them by the key they are logged under); its ``pictures`` setting
says how many items they show, 0 for none. :class:`Pictures`, a callback on every trainer that
zoo makes (``zoo fit``'s test and ``zoo eval``), calls it once the evaluation has ended, on the
global rank only, into ``<run folder>/pictures/``, and logs what it wrote: PNGs as images and
GIFs as videos (wandb's; the csv logger keeps neither, the files stay in the run folder).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import torch

from zoo.errors import RecipeError

#: the folder of a run's pictures, under the trainer's root folder (the run folder)
PICTURES_FOLDER = "pictures"


class Pictures(L.Callback):
    """After each test (an evaluation), draw the task's pictures on the global rank and log them."""

    def on_test_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        draw = getattr(pl_module, "draw_pictures", None)
        if draw is None or getattr(pl_module, "pictures", 0) <= 0:
            return
        if not trainer.is_global_zero or not trainer.default_root_dir:
            return
        with torch.no_grad():
            drawn = draw(Path(trainer.default_root_dir) / PICTURES_FOLDER)
        log_pictures(trainer.logger, drawn)


def log_pictures(logger: Any, drawn: Mapping[str, Sequence[Path]]) -> None:
    """Log each key's PNGs as images and its GIFs as videos (``<key>_gif``), when ``logger`` can
    (wandb's can, the csv logger cannot)."""
    log_image = getattr(logger, "log_image", None)
    log_video = getattr(logger, "log_video", None)
    for key, paths in drawn.items():
        images = [str(p) for p in paths if Path(p).suffix == ".png"]
        videos = [str(p) for p in paths if Path(p).suffix == ".gif"]
        if log_image is not None and images:
            log_image(key=key, images=images)
        if log_video is not None and videos:
            log_video(key=f"{key}_gif", videos=videos, format=["gif"] * len(videos))


def picture_count(pictures: int | bool, default: int) -> int:
    """A task's ``pictures`` setting as a count: ``true`` and ``false``, which recipes and
    checkpoints written before ``pictures`` was a count in every task hold, read as the task's
    ``default`` and 0.

    Raises:
        RecipeError: a negative count.
    """
    if isinstance(pictures, bool):
        return default if pictures else 0
    if pictures < 0:
        raise RecipeError(f"task.pictures is a count of items to draw (0: none), got {pictures}")
    return int(pictures)
