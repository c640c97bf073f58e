"""What zoo keeps off the console of a fit or an evaluation: Lightning's messages that a user
cannot act on, each matched by its own wording, so that every other warning still shows."""

from __future__ import annotations

import logging
import re
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

from torch import nn

#: Lightning's loggers of ``rank_zero_info`` messages
_RANK_ZERO_LOGGERS = (
    "lightning.pytorch.utilities.rank_zero",
    "lightning.fabric.utilities.rank_zero",
)

#: warnings that zoo's own doing explains, by the message's start (regular expressions)
_EXPECTED = (
    # a resumed run's checkpoint folder is not empty
    r"Checkpoint directory .* exists and is not empty\.",
    # a batch left out by NonFiniteLoss(mode="skip"), which says so itself
    r"`training_step` returned `None`",
    # a manually optimised task (a GAN) checkpoints the state after a batch's updates, with that
    # batch counted (OneStepPerBatch): a resumed run goes on from there exactly
    r"Using ModelCheckpoint with manual optimization and every_n_train_steps",
    # Lightning's own use of a torch API that torch deprecated; nothing in a recipe causes it
    r"`isinstance\(treespec, LeafSpec\)` is deprecated",
)


class _DropAdvertisement(logging.Filter):
    """Drops Lightning's "💡 Tip: ... try installing ..." line."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("💡 Tip:")


def frozen_module_count(task: nn.Module) -> int:
    """How many modules are in eval mode on purpose: those under the task's ``frozen``
    submodules (counting each submodule itself)."""
    names = getattr(task, "frozen", ())
    return sum(
        sum(1 for m in getattr(task, name).modules() if not m.training)
        for name in names
        if isinstance(getattr(task, name, None), nn.Module)
    )


@contextmanager
def quiet_lightning(task: nn.Module | None = None) -> Iterator[None]:
    """Silence, inside the block, the messages zoo's own setup explains.

    Lightning's "Found N module(s) in eval mode" is silenced only when N is exactly the number
    of modules that ``task`` freezes on purpose (:func:`frozen_module_count`): any other module
    left in eval mode is still reported.
    """
    drop = _DropAdvertisement()
    loggers = [logging.getLogger(name) for name in _RANK_ZERO_LOGGERS]
    with warnings.catch_warnings():
        for message in _EXPECTED:
            warnings.filterwarnings("ignore", message)
        frozen = frozen_module_count(task) if task is not None else 0
        if frozen:
            warnings.filterwarnings(
                "ignore",
                re.escape(f"Found {frozen} module(s) in eval mode at the start of training."),
            )
        for logger in loggers:
            logger.addFilter(drop)
        try:
            yield
        finally:
            for logger in loggers:
                logger.removeFilter(drop)
