"""Datasets derived from an earlier stage's model, made once and cached by its checkpoint.

A stage may train on what a required stage's model made: a cascade's stage on the previous
stage's predicted context frames, a grasp net on the shapes a voxel LDM generated. The task
names the producing stage in its table of required stages (a ``"checkpoint"`` row of
:class:`zoo.tasks.RequiredStage`) and hands its datamodule a :class:`DerivedData`; the
datamodule fills the entry with the producing model (loaded only when the entry is missing)
and reads it back, through :meth:`DerivedData.load`, the one way to do it.

The entry is ``$ZOO_HOME/cache/<kind>/<stage hash>-<checkpoint digest>-<settings>[-<parts>]``:
a refit of the producing recipe with other weights, or other settings of the making, is
another entry; ``parts`` name what else of the consuming data it depends on (its own entry).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any, TypeVar

from zoo.data.cache import CacheFolder, CacheWriter
from zoo.paths import cache_root

log = logging.getLogger("zoo")
T = TypeVar("T")


@dataclass(frozen=True)
class DerivedData:
    """What an earlier stage's checkpoint makes for a datamodule.

    Attributes:
        kind: the cache's folder under ``$ZOO_HOME/cache`` (``"predictions"``, ``"generated"``).
        source: the producing stage's checkpoint.
        settings: what else determines the data, in the entry's order (``{"n": 500, "g": 2.0}``
            becomes ``-n500-g2``).
        what: the data in words, for the log (``"the previous stage's predictions"``).
    """

    kind: str
    source: Path
    settings: Mapping[str, Any] = field(default_factory=dict)
    what: str = "derived data"

    def key(self, *parts: str) -> str:
        """``<stage hash>-<checkpoint digest>-<name><value>...[-<part>...]``.

        Raises:
            RecipeError: the checkpoint carries no run hash (not written by zoo).
        """
        settings = [
            f"{k}{v:g}" if isinstance(v, float) else f"{k}{v}" for k, v in self.settings.items()
        ]
        return "-".join([self.source_key, *settings, *parts])

    @cached_property
    def source_key(self) -> str:
        """``<stage hash>-<checkpoint digest>`` of :attr:`source` (its file hashed once)."""
        from zoo.checkpoint import checkpoint_key

        return checkpoint_key(self.source)

    def beside(self, kind: str, what: str) -> DerivedData:
        """Data of another ``kind`` made from this one (the labels of generated shapes): the
        same source and settings, its checkpoint not hashed again."""
        other = replace(self, kind=kind, what=what)
        other.__dict__["source_key"] = self.source_key  # what cached_property would store
        return other

    def entry(self, format_version: int, *parts: str) -> CacheFolder:
        """The cache entry of this data (``parts``: what else of the consuming data it
        depends on)."""
        return CacheFolder(cache_root(self.kind) / self.key(*parts), format_version)

    def load(
        self,
        format_version: int,
        fill: Callable[[CacheWriter], None],
        read: Callable[[CacheFolder], T],
        *parts: str,
    ) -> T:
        """``read`` of the entry, filled first by ``fill`` (which runs the producing model)
        when it is missing or broken."""
        entry = self.entry(format_version, *parts)
        if entry.complete:
            log.info("data: using %s %s", self.what, entry.folder)
        return entry.load(fill, read)
