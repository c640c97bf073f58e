"""zoo: a Lightning-based model zoo, with a plugin registry, for generative models in robot
perception.

``zoo.load(ckpt)`` rebuilds a trained task from its checkpoint; ``zoo.registry`` holds the
components; ``zoo.metrics`` can be used on its own.
"""

from __future__ import annotations

from typing import Any

from zoo import moved

__version__ = "0.2.0"

moved.install()  # the import paths of zoo 0.1.0 (zoo.moved.MOVED), for one release


def load(path: Any) -> Any:
    """Rebuild the trained task of a zoo checkpoint (see :func:`zoo.checkpoint.load`)."""
    from zoo.checkpoint import load as _load

    return _load(path)


__all__ = ["__version__", "load"]
