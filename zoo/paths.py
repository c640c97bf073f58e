"""Where zoo keeps runs and caches: ``$ZOO_HOME`` (default ``./.zoo``); caches may live apart
under ``$ZOO_CACHE`` (default ``$ZOO_HOME/cache``), e.g. on a disk shared by several users."""

from __future__ import annotations

import os
from pathlib import Path


def zoo_home() -> Path:
    """The root of runs and caches: ``$ZOO_HOME``, or ``.zoo`` in the working directory."""
    return Path(os.environ.get("ZOO_HOME", ".zoo")).expanduser().absolute()


def runs_root() -> Path:
    """``$ZOO_HOME/runs``: one folder per recipe name, one sub-folder per resolved-recipe hash."""
    return zoo_home() / "runs"


def cache_root(kind: str) -> Path:
    """``$ZOO_CACHE/<kind>``: content-addressed artifacts such as prepared datasets."""
    root = os.environ.get("ZOO_CACHE")
    base = Path(root).expanduser().absolute() if root else zoo_home() / "cache"
    return base / kind
