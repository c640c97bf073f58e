"""The plugin API's version, and the changes of it that a plugin written earlier meets.

The plugin API is what docs/PLUGINS.md documents: the base classes a plugin subclasses, the
signatures zoo calls, the import paths. :data:`VERSION` is its version (docs/PLUGINS.md,
"Plugin API versions", lists each with the zoo release that brought it). A change that a plugin
written against an earlier version would trip on is a :class:`Change` in :data:`CHANGES`; the
base class concerned detects the old way (a ``super().__init__`` with the old arguments, a
method without the new parameter) and raises :class:`~zoo.errors.PluginAPIError`, one line
naming the change and the section of the docs, instead of a ``TypeError`` deep inside a fit.
CHANGELOG.md lists the changes under "Plugin API".
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

from zoo.errors import PluginAPIError

#: the version of the plugin API that this zoo implements
VERSION = 2
#: the zoo release that brought each version
RELEASES = {1: "0.1.0", 2: "0.2.0"}
SECTION = "Plugin API versions"


@dataclass(frozen=True)
class Change:
    """One change of the plugin API.

    Attributes:
        version: the version that made it.
        old: the old way, as a plugin wrote it.
        new: what to write instead.
    """

    version: int
    old: str
    new: str

    def error(self, where: str) -> PluginAPIError:
        """The one-line error for ``where`` (a plugin class), which uses the old way."""
        return PluginAPIError(
            f"{where}: {self.old} is plugin API {self.version - 1}; since plugin API "
            f"{self.version} (zoo {RELEASES[self.version]}) {self.new} (docs/PLUGINS.md, "
            f'"{SECTION}")'
        )


CHANGES = {
    "denoiser_sizes": Change(
        2,
        "Denoiser.__init__(dim, cond_dim)",
        "a denoiser of a flat latent subclasses zoo.models.denoisers.VectorDenoiser, which "
        "takes (dim, cond_dim) and calls its denoise(x, t, pooled); any other calls "
        "Denoiser.__init__() without arguments and reads forward(x, t, cond: Condition)",
    ),
    "objective_rng": Change(
        2,
        "an objective's loss() or sample() without rng",
        "loss(denoiser, x1, cond, x0=None, rng=None) and sample(denoiser, cond, steps, "
        "x0=None, shape=None, rng=None) draw every random number from rng",
    ),
    "metric_row": Change(
        2,
        "new_metric_row() without (split, row)",
        "an evaluation table's task makes each row's metrics in new_metric_row(split, row)",
    ),
    "load_submodule": Change(
        2,
        "zoo.checkpoint.load_submodule(module, path, prefix)",
        "a task declares what it loads of a required stage in required_stages(), rows of "
        'zoo.tasks.RequiredStage(stage, task_class, "weights", into=..., prefix=...)',
    ),
}


def check_method(cls: type, name: str, parameter: str, change: str) -> None:
    """Raise the error of ``CHANGES[change]`` when ``cls`` defines ``name`` (not inherited)
    without the parameter ``parameter``."""
    method: Callable | None = cls.__dict__.get(name)
    if method is None or not callable(method):
        return
    try:
        parameters = inspect.signature(method).parameters
    except (TypeError, ValueError):
        return
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    if parameter not in parameters and not takes_any:
        raise CHANGES[change].error(f"{cls.__module__}.{cls.__qualname__}.{name}")
