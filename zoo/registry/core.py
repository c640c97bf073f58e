"""One kind's registry of components (:class:`Registry`) and its entries (:class:`Entry`).

Every registry registers itself in ``_REGISTRIES`` by its kind; :mod:`zoo.registry.kinds` holds
zoo's own kinds, :mod:`zoo.registry.discovery` fills them from the index and the entry points,
:mod:`zoo.registry.schema` checks a node against a constructor before building it.
"""

from __future__ import annotations

import difflib
import re
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from zoo.errors import RegistryError

if typing.TYPE_CHECKING:
    from zoo.registry.schema import Factory

ENTRY_POINT_GROUP = "zoo.plugins"
#: the prefix of an entry point that declares a kind: ``kind/<name>``
KIND = "kind"
#: how to regenerate the index of zoo's own components
INDEX_COMMAND = "python -m zoo.registry.component_index"


#: every kind's registry, by kind
_REGISTRIES: dict[str, Registry] = {}


@dataclass
class Entry:
    """One registered component.

    ``obj`` is ``None`` until the component's module is imported (zoo's components are known
    from :mod:`zoo.registry.component_index`, plugins from their entry points); ``target`` is always
    known (``module:qualname``), and ``source`` says where the entry comes from: ``zoo`` or
    ``plugin <distribution> <version>``.
    """

    kind: str
    name: str
    target: str
    source: str
    obj: Any = None
    entry_point: metadata.EntryPoint | None = None

    @property
    def full_name(self) -> str:
        return f"{self.kind}/{self.name}"


def _target_of(obj: Any) -> str:
    return f"{obj.__module__}:{obj.__qualname__}"


class Registry:
    """Named components of one kind.

    Args:
        kind: the kind, singular and lower case (``"denoiser"``); the prefix of every full name.
        base: the kind's base class as ``module:qualname``, for ``zoo list --kinds`` (not
            imported).
        source: where the kind comes from: ``zoo`` or ``plugin <distribution> <version>``.
    """

    def __init__(self, kind: str, base: str = "", source: str = "zoo") -> None:
        if not re.fullmatch(r"[a-z][a-z0-9_]*", kind) or kind == KIND:
            raise RegistryError(
                f"registry kind {kind!r} must be lower-case snake_case, and not {KIND!r}"
            )
        if kind in _REGISTRIES:
            raise RegistryError(
                f"a registry of kind {kind!r} exists already ({_REGISTRIES[kind].source})"
            )
        self.kind = kind
        self.base = base
        self.source = source
        self._entries: dict[str, Entry] = {}
        _REGISTRIES[kind] = self

    # -- registration -------------------------------------------------------------------------

    def register(self, name: str) -> Callable[[Any], Any]:
        """Decorator that registers a class or function under ``name``.

        A name that is taken raises :class:`~zoo.errors.RegistryError` naming both definitions,
        except when the taken entry is the not-yet-imported plugin entry point of this very
        object (a plugin module may use the decorator and declare the entry point too).
        """
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
            raise RegistryError(
                f"{self.kind}/{name}: a component name may use letters, digits, '_', '-', '.'"
            )

        def decorator(obj: Any) -> Any:
            self._add(Entry(self.kind, name, _target_of(obj), "zoo", obj))
            return obj

        return decorator

    def _add(self, entry: Entry) -> None:
        old = self._entries.get(entry.name)
        if old is not None:
            if old.target == entry.target:  # an index or entry point entry and its decorator
                old.obj = old.obj if old.obj is not None else entry.obj
                return
            raise RegistryError(
                f"duplicate component {entry.full_name}: defined by {old.target} ({old.source}) "
                f"and by {entry.target} ({entry.source}); rename one of them"
            )
        self._entries[entry.name] = entry

    # -- lookup -------------------------------------------------------------------------------

    def entries(self) -> list[Entry]:
        """All entries of this kind, zoo's and plugins', without importing any plugin."""
        from zoo.registry.discovery import _discover

        _discover()
        return list(self._entries.values())

    def names(self) -> list[str]:
        """Registered names, naturally sorted."""
        return sorted((e.name for e in self.entries()), key=natural_key)

    def __contains__(self, name: str) -> bool:
        from zoo.registry.discovery import _discover

        _discover()
        return name in self._entries

    def get(self, name: str) -> Any:
        """The object registered as ``name``, importing its module (zoo's or a plugin's) if
        needed."""
        from zoo.registry.discovery import _discover

        _discover()
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            raise RegistryError(self._unknown_message(str(name)))
        if entry.obj is None:
            from zoo.registry.discovery import _load

            _load(entry)
        return entry.obj

    def _unknown_message(self, name: str) -> str:
        names = self.names()
        close = difflib.get_close_matches(name, names, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return (
            f"unknown {self.kind} {name!r}; {hint}registered {self.kind}s: "
            f'{", ".join(names) or "(none)"} (see `zoo list "{self.kind}/*"`)'
        )

    # -- building -----------------------------------------------------------------------------

    def factory(self, cfg: Mapping[str, Any], path: str | None = None) -> Factory[Any]:
        """The :class:`Factory` of the component that the node ``cfg`` names, its keys and types
        checked (all but the required keys, which its owner may supply when it calls it).

        Args:
            cfg: a mapping with ``name`` and the constructor's arguments; nested nodes for
                parameters annotated with a component class are built (or made factories of)
                recursively.
            path: where the node sits in the recipe (``"task.denoiser"``), for error messages.
        """
        path = path or self.kind
        if not isinstance(cfg, Mapping):
            raise RegistryError(
                f"{path}: expected {_a(self.kind)} node (a mapping with `name:`), "
                f"got {type(cfg).__name__} {cfg!r}"
            )
        if "name" not in cfg:
            raise RegistryError(
                f"{path}: {_a(self.kind)} node needs `name:`, one of: {', '.join(self.names())}"
            )
        kwargs = {k: v for k, v in cfg.items() if k != "name"}
        name = cfg["name"]
        if not isinstance(name, str):
            raise RegistryError(
                f"{path}.name: expected the name of {_a(self.kind)} (a string), got "
                f"{type(name).__name__} {name!r}; one of: {', '.join(self.names())}"
            )
        try:
            obj = self.get(name)
        except RegistryError as exc:  # say which node names it
            raise RegistryError(f"{path}.name: {exc}") from exc
        from zoo.registry.schema import Factory, check_arguments

        what = f"{self.kind}/{name}"
        checked = check_arguments(obj, kwargs, what, path, require_all=False)
        return Factory(obj, **checked)._placed(what, path)

    def build(self, cfg: Mapping[str, Any], path: str | None = None, **supplied: Any) -> Any:
        """Build the component that the node ``cfg`` names, checking its keys and types first.

        Args:
            cfg: a mapping with ``name`` and the constructor's arguments (see :meth:`factory`).
            path: where the node sits in the recipe (``"task.vae"``), for error messages.
            **supplied: arguments supplied by zoo rather than the recipe, passed where the
                constructor takes them (see :class:`Factory`).
        """
        return self.factory(cfg, path)(**supplied)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {len(self._entries)} entries)"


# What a constructor raises when the recipe's values cannot work (a ValueError of its own
# checks; a negative size reaching torch is a RuntimeError; an argument that a ``**kwargs``
# signature hid is a TypeError).


_VALUE_ERRORS = (ValueError, TypeError, RuntimeError, ArithmeticError)


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return first if isinstance(exc, ValueError) else f"{type(exc).__name__}: {first}"


def _a(kind: str) -> str:
    """``kind`` with its indefinite article: "an encoding", "a vae"."""
    return f"{'an' if kind[:1] in 'aeiou' else 'a'} {kind}"


def natural_key(text: str) -> list[Any]:
    """Sort key that orders ``unet2`` before ``unet10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", text)]
