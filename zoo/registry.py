"""Registries of components, plugins found through entry points, and building from a config.

One :class:`Registry` per kind of component (``encoding``, ``vae``, ``denoiser``, ...). Every
component has the name ``kind/name`` everywhere: in ``zoo list``, in entry points and in errors.
A recipe node names its component (``name: resmlp``) and its place in the recipe gives the kind.

zoo's own components register with a decorator::

    from zoo.registry import DENOISERS

    @DENOISERS.register("resmlp")
    class ResMLP(nn.Module): ...

A third-party package declares one entry point per component in the group ``zoo.plugins``,
named ``kind/name`` and pointing at the object::

    [project.entry-points."zoo.plugins"]
    "denoiser/my_unet" = "mypkg.nets:MyUNet"

zoo lists plugins without importing them and imports one when its name is first asked for.
``ZOO_PLUGINS=0`` switches discovery off.

:meth:`Registry.build` checks a config against the constructor's signature before calling it:
type hints are the schema. A parameter whose annotation is a class with a ``zoo_kind`` attribute
takes a nested node (a mapping with ``name:``) that is built from that kind's registry.

This module imports nothing heavy (no torch) so that listing and error messages stay fast.
"""

from __future__ import annotations

import difflib
import fnmatch
import importlib
import inspect
import os
import re
import types
import typing
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from zoo.errors import RegistryError, ZooError

ENTRY_POINT_GROUP = "zoo.plugins"

# Modules whose import registers zoo's own components.
_BUILTIN_MODULES = ("zoo.models", "zoo.metrics", "zoo.datamodules.grasps", "zoo.tasks")


@dataclass
class Entry:
    """One registered component.

    ``obj`` is ``None`` for a plugin that has not been imported yet; ``target`` is always known
    (``module:qualname``), and ``source`` says where the entry comes from: ``zoo`` or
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
    """

    def __init__(self, kind: str) -> None:
        if not re.fullmatch(r"[a-z][a-z0-9_]*", kind):
            raise ValueError(f"registry kind {kind!r} must be lower-case snake_case")
        if kind in _REGISTRIES:
            raise RegistryError(f"a registry of kind {kind!r} exists already")
        self.kind = kind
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
            if old.obj is None and old.target == entry.target:
                old.obj = entry.obj  # the plugin's module registered itself while being imported
                return
            raise RegistryError(
                f"duplicate component {entry.full_name}: defined by {old.target} ({old.source}) "
                f"and by {entry.target} ({entry.source}); rename one of them"
            )
        self._entries[entry.name] = entry

    # -- lookup -------------------------------------------------------------------------------

    def entries(self) -> list[Entry]:
        """All entries of this kind, zoo's and plugins', without importing any plugin."""
        _discover()
        return list(self._entries.values())

    def names(self) -> list[str]:
        """Registered names, naturally sorted."""
        return sorted((e.name for e in self.entries()), key=natural_key)

    def __contains__(self, name: str) -> bool:
        _discover()
        return name in self._entries

    def get(self, name: str) -> Any:
        """The object registered as ``name``, importing its plugin if needed."""
        _discover()
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            raise RegistryError(self._unknown_message(str(name)))
        if entry.obj is None:
            _load_plugin(entry)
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

    def build(self, cfg: Mapping[str, Any], path: str | None = None, **extra: Any) -> Any:
        """Build the component that the node ``cfg`` names, checking its keys and types first.

        Args:
            cfg: a mapping with ``name`` and the constructor's arguments; nested nodes for
                parameters annotated with a component class are built recursively.
            path: where the node sits in the recipe (``"task.vae"``), for error messages.
            **extra: arguments supplied by zoo rather than the recipe (not checked for type).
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
        kwargs = check_arguments(obj, kwargs, f"{self.kind}/{name}", path)
        try:
            return obj(**kwargs, **extra)
        except ZooError:
            raise  # says what to change already
        except _VALUE_ERRORS as exc:  # the constructor refused the values: say where they sit
            raise RegistryError(f"{path} ({self.kind}/{name}): {_first_line(exc)}") from exc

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


_REGISTRIES: dict[str, Registry] = {}

ENCODINGS = Registry("encoding")
VAES = Registry("vae")
DENOISERS = Registry("denoiser")
OBJECTIVES = Registry("objective")
CONDITIONERS = Registry("conditioner")
TASKS = Registry("task")
DATAMODULES = Registry("datamodule")
METRICS = Registry("metric")


def registry(kind: str) -> Registry:
    """The registry of ``kind``; an unknown kind is an error listing the kinds."""
    try:
        return _REGISTRIES[kind]
    except KeyError:
        raise RegistryError(
            f"unknown component kind {kind!r}; kinds: {', '.join(sorted(_REGISTRIES))}"
        ) from None


def kinds() -> list[str]:
    return sorted(_REGISTRIES)


def lookup(full_name: str) -> Any:
    """The object named ``kind/name``."""
    kind, sep, name = full_name.partition("/")
    if not sep:
        raise RegistryError(f"{full_name!r}: component names have the form kind/name")
    return registry(kind).get(name)


def list_entries(pattern: str = "*") -> list[Entry]:
    """Entries whose ``kind/name`` matches the fnmatch ``pattern``, naturally sorted.

    A pattern without ``/`` or wildcard also matches as a kind (``zoo list denoiser``).
    """
    _discover()
    if "/" not in pattern and not any(c in pattern for c in "*?["):
        pattern = f"{pattern}/*"
    found = [
        e
        for reg in _REGISTRIES.values()
        for e in reg._entries.values()
        if fnmatch.fnmatchcase(e.full_name, pattern)
    ]
    return sorted(found, key=lambda e: natural_key(e.full_name))


def natural_key(text: str) -> list[Any]:
    """Sort key that orders ``unet2`` before ``unet10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", text)]


# -- discovery ------------------------------------------------------------------------------------

_discovered = False


def _discover() -> None:
    """Register zoo's own components, then every plugin entry point (without importing it)."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    for module in _BUILTIN_MODULES:
        importlib.import_module(module)
    if os.environ.get("ZOO_PLUGINS", "1").strip().lower() in ("0", "false", "no", "off"):
        return
    for ep in _plugin_entry_points():
        dist = getattr(ep, "dist", None)
        source = f"plugin {dist.name} {dist.version}" if dist is not None else "plugin"
        kind, sep, name = ep.name.partition("/")
        if not sep or kind not in _REGISTRIES:
            raise RegistryError(
                f"entry point {ep.name!r} = {ep.value!r} ({source}) in group {ENTRY_POINT_GROUP!r} "
                f"must be named kind/name with kind one of: {', '.join(sorted(_REGISTRIES))}"
            )
        _REGISTRIES[kind]._add(Entry(kind, name, ep.value, source, None, ep))


def _plugin_entry_points() -> Iterator[metadata.EntryPoint]:
    seen: set[tuple[str, str]] = set()
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if (ep.name, ep.value) not in seen:  # a distribution found twice on sys.path
            seen.add((ep.name, ep.value))
            yield ep


def _load_plugin(entry: Entry) -> None:
    assert entry.entry_point is not None
    try:
        obj = entry.entry_point.load()
    except Exception as exc:  # any failure inside third-party code: name the plugin
        raise RegistryError(
            f"plugin {entry.full_name} ({entry.source}, entry point {entry.target}) failed to "
            f"import: {type(exc).__name__}: {exc}"
        ) from exc
    entry.obj = obj


def reset_discovery() -> None:
    """Forget discovered plugins so that the next lookup searches the entry points again.

    For tests and notebooks that install a plugin while running; zoo's own entries stay.
    """
    global _discovered
    for reg in _REGISTRIES.values():
        reg._entries = {k: e for k, e in reg._entries.items() if e.entry_point is None}
    _discovered = False
    importlib.invalidate_caches()


# -- checking arguments against a signature --------------------------------------------------------


def check_arguments(
    obj: Callable[..., Any], kwargs: Mapping[str, Any], what: str, path: str
) -> dict[str, Any]:
    """Check ``kwargs`` against the signature of ``obj`` and build nested component nodes.

    Raises :class:`~zoo.errors.RegistryError` for an unknown key (listing the valid keys and the
    closest match), a missing required key, or a value of the wrong type.

    Returns:
        The keyword arguments, with nested component nodes built.
    """
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return dict(kwargs)
    hints = _type_hints(obj)
    params = {
        n: p
        for n, p in sig.parameters.items()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and n != "self"
    }
    takes_any = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key not in params:
            if takes_any:
                out[key] = value
                continue
            close = difflib.get_close_matches(key, list(params), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise RegistryError(
                f"{path}.{key}: unknown key for {what}; {hint}valid keys: "
                f"{', '.join(params) or '(none)'}"
            )
        if value is None and params[key].default is None:
            out[key] = None  # null where the default is None: the default, whatever the hint
            continue
        out[key] = _check_value(value, hints.get(key), f"{path}.{key}", what)
    missing = [n for n, p in params.items() if p.default is p.empty and n not in kwargs]
    if missing:
        raise RegistryError(
            f"{path}: missing required key{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)} for {what}"
        )
    return out


def _type_hints(obj: Any) -> dict[str, Any]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        return typing.get_type_hints(target)
    except Exception:  # unresolvable forward references: check keys but not types
        return {}


def _component_kind(hint: Any) -> str | None:
    kind = getattr(hint, "zoo_kind", None) if inspect.isclass(hint) else None
    return kind if isinstance(kind, str) and kind in _REGISTRIES else None


def _check_value(value: Any, hint: Any, path: str, what: str) -> Any:
    """Build nested nodes and check ``value`` against ``hint``; return the value to pass."""
    if hint is None or hint is Any:
        return value
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _check_value(value, arg, path, what)
            except RegistryError as exc:
                errors.append(exc)
        if len(errors) == 1:
            raise errors[0]
        raise _type_error(value, hint, path, what)
    kind = _component_kind(hint)
    if kind is not None:
        if isinstance(value, Mapping):
            return _REGISTRIES[kind].build(value, path)
        if isinstance(value, hint):
            return value
        raise RegistryError(
            f"{path}: expected {_a(kind)} node (a mapping with `name:`) for {what}, "
            f"got {type(value).__name__} {value!r}"
        )
    if _is_unchecked_class(hint) and _is_container_or_null(value) and not isinstance(value, hint):
        # a class we cannot check a value against: a scalar may be coerced by the
        # constructor (a path given as text), but no YAML null, list or mapping is one
        raise _type_error(value, hint, path, what)
    if origin is typing.Literal:
        if value not in args:
            raise RegistryError(
                f"{path}: {value!r} is not allowed for {what}; choose one of: "
                f"{', '.join(repr(a) for a in args)}"
            )
        return value
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise _type_error(value, hint, path, what)
    if hint is int or hint is str or hint is bool:
        if isinstance(value, hint) and not (hint is int and isinstance(value, bool)):
            return value
        raise _type_error(value, hint, path, what)
    if origin in (list, tuple, Sequence) or hint in (list, tuple):
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
            raise _type_error(value, hint, path, what)
        item_hint = args[0] if args and (origin is not tuple or args[-1] is Ellipsis) else None
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise _type_error(value, hint, path, what)
            items = [
                _check_value(v, a, f"{path}[{i}]", what)
                for i, (v, a) in enumerate(zip(value, args, strict=True))
            ]
        else:
            items = [_check_value(v, item_hint, f"{path}[{i}]", what) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or hint in (dict,):
        if not isinstance(value, Mapping):
            raise _type_error(value, hint, path, what)
        return dict(value)
    return value  # an annotation we do not check (a tensor type, a protocol, ...)


def _is_unchecked_class(hint: Any) -> bool:
    """A plain class other than the builtins that :func:`_check_value` checks itself."""
    return (
        inspect.isclass(hint)
        and typing.get_origin(hint) is None
        and hint not in (type(None), int, float, str, bool, list, tuple, dict)
    )


def _is_container_or_null(value: Any) -> bool:
    return value is None or isinstance(value, (Mapping, list, tuple))


def _type_error(value: Any, hint: Any, path: str, what: str) -> RegistryError:
    return RegistryError(
        f"{path}: expected {_hint_name(hint)} for {what}, got {type(value).__name__} {value!r}"
    )


def _hint_name(hint: Any) -> str:
    """A type hint as a recipe writer reads it: ``int | None``, ``'eps' | 'v'``, ``list[int]``."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_hint_name(a) for a in typing.get_args(hint))
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(hint))
    if hint is type(None):
        return "None"
    if origin is not None:
        return str(hint).replace("typing.", "")
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def accepts_key(cfg: Mapping[str, Any], key: str) -> bool:
    """Whether the dotted ``key`` names an argument of the component whose node holds it.

    ``data.n_surface_samples`` is accepted when the ``data`` node's datamodule takes
    ``n_surface_samples``, whether or not the recipe writes it; nested component nodes
    (``task.vae.encoding.n_freqs``) are followed through their constructors' type hints, and
    ``requires.<stage>.`` into the stage's own recipe.
    """
    parts = key.split(".")
    while parts[:1] == ["requires"] and len(parts) > 2:
        cfg = (cfg.get("requires") or {}).get(parts[1])
        if not isinstance(cfg, Mapping):
            return False
        parts = parts[2:]
    top = {"data": "datamodule", "task": "task"}
    if len(parts) < 2 or parts[0] not in top:
        return False
    node: Any = cfg.get(parts[0])
    kind = top[parts[0]]
    for i, part in enumerate(parts[1:]):
        if not isinstance(node, Mapping) or "name" not in node:
            return False
        try:
            obj = _REGISTRIES[kind].get(str(node["name"]))
        except RegistryError:
            return False
        params = inspect.signature(obj).parameters
        if part not in params:
            return False
        if i == len(parts) - 2:
            return True
        hint = _type_hints(obj).get(part)
        args = (
            typing.get_args(hint)
            if typing.get_origin(hint) in (typing.Union, types.UnionType)
            else (hint,)
        )
        kinds = [k for k in (_component_kind(a) for a in args) if k]
        if not kinds:
            return False
        kind, node = kinds[0], node.get(part)
    return False
