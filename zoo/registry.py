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

An entry point named ``kind/<name>`` declares a new kind (``"kind/grasp_sampler" =
"mypkg.grasps:GraspSampler"``, pointing at the kind's base class), whose components other entry
points then name (``"grasp_sampler/antipodal" = "mypkg.grasps:AntipodalSampler"``).

zoo's own components are listed in the generated :mod:`zoo.component_index` (``python -m
zoo.component_index`` writes it; a test checks that it is current), so zoo knows every name,
zoo's and the plugins', and what it would import, without importing anything. A component's
module is imported when its name is first asked for; a plugin that fails to import is reported
with its distribution and entry point. ``ZOO_PLUGINS=0`` switches plugin discovery off.

:meth:`Registry.build` checks a config against the constructor's signature before calling it:
type hints are the schema. A parameter whose annotation is a class with a ``zoo_kind`` attribute
takes a nested node (a mapping with ``name:``) that is built from that kind's registry; one
annotated ``Factory[that class]`` takes a node that is checked now and built later by its owner,
with the arguments the owner supplies (a task supplies its denoiser's sizes).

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
from typing import Any, Generic, TypeVar

from zoo.errors import RegistryError, ZooError

ENTRY_POINT_GROUP = "zoo.plugins"
#: the prefix of an entry point that declares a kind: ``kind/<name>``
KIND = "kind"
#: how to regenerate the index of zoo's own components
INDEX_COMMAND = "python -m zoo.component_index"

T = TypeVar("T")


@dataclass
class Entry:
    """One registered component.

    ``obj`` is ``None`` until the component's module is imported (zoo's components are known
    from :mod:`zoo.component_index`, plugins from their entry points); ``target`` is always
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
        _discover()
        return list(self._entries.values())

    def names(self) -> list[str]:
        """Registered names, naturally sorted."""
        return sorted((e.name for e in self.entries()), key=natural_key)

    def __contains__(self, name: str) -> bool:
        _discover()
        return name in self._entries

    def get(self, name: str) -> Any:
        """The object registered as ``name``, importing its module (zoo's or a plugin's) if
        needed."""
        _discover()
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            raise RegistryError(self._unknown_message(str(name)))
        if entry.obj is None:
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


_REGISTRIES: dict[str, Registry] = {}

ENCODINGS = Registry("encoding", "zoo.models.encodings:PositionalEncoding")
VAES = Registry("vae", "torch.nn:Module")  # vae/occupancy (points), vae/voxel (grids)
DENOISERS = Registry("denoiser", "zoo.models.denoisers.base:Denoiser")
OBJECTIVES = Registry("objective", "zoo.models.objectives.base:Objective")
CONDITIONERS = Registry("conditioner", "zoo.models.condition:Conditioner")
TASKS = Registry("task", "zoo.tasks.base:Task")
DATAMODULES = Registry("datamodule", "lightning.pytorch:LightningDataModule")
METRICS = Registry("metric", "torchmetrics:Metric")
FEATURE_EXTRACTORS = Registry(
    "feature_extractor", "zoo.models.feature_extractors.base:FeatureExtractor"
)
TACTILE_CODES = Registry("tactile_code", "zoo.models.tactile_codes.base:TactileCode")
GENERATORS = Registry("generator", "zoo.models.gan.base:Generator")
DISCRIMINATORS = Registry("discriminator", "zoo.models.gan.base:Discriminator")
GRASP_EVALUATORS = Registry("grasp_evaluator", "zoo.models.grasp_evaluator:GraspEvaluator")


def registry(kind: str) -> Registry:
    """The registry of ``kind`` (zoo's, or one a plugin declares); an unknown kind is an error
    listing the kinds."""
    if kind not in _REGISTRIES:
        _discover()  # a plugin may declare it
    try:
        return _REGISTRIES[kind]
    except KeyError:
        raise RegistryError(
            f"unknown component kind {kind!r}; kinds: {', '.join(kinds())} (a plugin declares "
            f"a new one with an entry point named {KIND}/<name>, docs/PLUGINS.md)"
        ) from None


def kinds() -> list[str]:
    """Every kind, zoo's and the plugins' (discovered first)."""
    _discover()
    return sorted(_REGISTRIES)


def kind_registries() -> list[Registry]:
    """Every kind's registry, sorted by kind."""
    return [_REGISTRIES[k] for k in kinds()]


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
    """Register zoo's own components from the index, then every plugin kind and component from
    the entry points, all without importing them."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    from zoo.component_index import COMPONENTS

    for kind, names in COMPONENTS.items():
        if kind not in _REGISTRIES:
            raise RegistryError(
                f"zoo/component_index.py names the kind {kind!r}, which zoo does not have; "
                f"regenerate it: {INDEX_COMMAND}"
            )
        for name, target in names.items():
            _REGISTRIES[kind]._add(Entry(kind, name, target, "zoo"))
    if os.environ.get("ZOO_PLUGINS", "1").strip().lower() in ("0", "false", "no", "off"):
        return
    points = [(ep, _source_of(ep), *ep.name.partition("/")) for ep in _plugin_entry_points()]
    for ep, source, kind, sep, name in points:
        if kind == KIND and sep and name not in _REGISTRIES:
            Registry(name, base=ep.value, source=source)
    for ep, source, kind, sep, name in points:
        if kind == KIND and sep:
            continue
        if not sep or kind not in _REGISTRIES:
            raise RegistryError(
                f"entry point {ep.name!r} = {ep.value!r} ({source}) in group {ENTRY_POINT_GROUP!r} "
                f"must be named kind/name with kind one of: {', '.join(sorted(_REGISTRIES))}, or "
                f"declare its kind with an entry point named {KIND}/{kind or '<name>'}"
            )
        _REGISTRIES[kind]._add(Entry(kind, name, ep.value, source, None, ep))


def _source_of(ep: metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"plugin {dist.name} {dist.version}" if dist is not None else "plugin"


def _plugin_entry_points() -> Iterator[metadata.EntryPoint]:
    seen: set[tuple[str, str]] = set()
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if (ep.name, ep.value) not in seen:  # a distribution found twice on sys.path
            seen.add((ep.name, ep.value))
            yield ep


def _load(entry: Entry) -> None:
    """Import the object of an entry not imported yet: a plugin's entry point, or the module of
    one of zoo's own components (whose decorator fills the entry)."""
    if entry.entry_point is not None:
        try:
            obj = entry.entry_point.load()
        except Exception as exc:  # any failure inside third-party code: name the plugin
            raise RegistryError(
                f"plugin {entry.full_name} ({entry.source}, entry point {entry.target}) failed "
                f"to import: {type(exc).__name__}: {exc}"
            ) from exc
        entry.obj = obj
        return
    module = entry.target.partition(":")[0]
    importlib.import_module(module)
    if entry.obj is None:
        raise RegistryError(
            f"zoo/component_index.py says {module} registers {entry.full_name}, but importing "
            f"it did not; regenerate the index: {INDEX_COMMAND}"
        )


def reset_discovery() -> None:
    """Forget discovered plugins (their components and kinds) so that the next lookup searches
    the entry points again.

    For tests and notebooks that install a plugin while running; zoo's own entries stay.
    """
    global _discovered
    for kind in [k for k, reg in _REGISTRIES.items() if reg.source != "zoo"]:
        del _REGISTRIES[kind]
    for reg in _REGISTRIES.values():
        reg._entries = {k: e for k, e in reg._entries.items() if e.entry_point is None}
    _discovered = False
    importlib.invalidate_caches()


def scan_builtin_components() -> dict[str, dict[str, str]]:
    """``{kind: {name: "module:qualname"}}`` of every component that zoo's own modules register,
    found by importing every module of the package (slow: for writing the index)."""
    import pkgutil
    from pathlib import Path

    for module in pkgutil.walk_packages([str(Path(__file__).parent)], "zoo."):
        if module.name != "zoo.component_index":
            importlib.import_module(module.name)
    found: dict[str, dict[str, str]] = {}
    for kind in sorted(_REGISTRIES):
        names = {
            e.name: e.target
            for e in _REGISTRIES[kind]._entries.values()
            if e.entry_point is None and e.target.startswith("zoo.")
        }
        if names:
            found[kind] = dict(sorted(names.items(), key=lambda item: natural_key(item[0])))
    return found


def write_component_index(path: str | None = None) -> str:
    """Write :mod:`zoo.component_index` from :func:`scan_builtin_components`; returns its path."""
    import zoo.component_index

    path = path or zoo.component_index.__file__
    lines = [
        '"""zoo\'s own components by kind and name, and the object that registers each.',
        "",
        f"Generated by ``{INDEX_COMMAND}``; do not edit. zoo lists its components from here",
        "without importing them, and imports a component's module when its name is first used.",
        '"""',
        "",
        "COMPONENTS: dict[str, dict[str, str]] = {",
    ]
    for kind, names in scan_builtin_components().items():
        lines.append(f'    "{kind}": {{')
        lines += [f'        "{name}": "{target}",' for name, target in names.items()]
        lines.append("    },")
    lines += [
        "}",
        "",
        'if __name__ == "__main__":',
        "    from zoo.registry import write_component_index",
        "",
        '    print("wrote", write_component_index())',
        "",
    ]
    with open(path, "w") as f:
        f.write("\n".join(lines))
    return path


# -- checking arguments against a signature --------------------------------------------------------


def check_arguments(
    obj: Callable[..., Any],
    kwargs: Mapping[str, Any],
    what: str,
    path: str,
    require_all: bool = True,
) -> dict[str, Any]:
    """Check ``kwargs`` against the signature of ``obj`` and build nested component nodes.

    Raises :class:`~zoo.errors.RegistryError` for an unknown key (listing the valid keys and the
    closest match), a missing required key (unless not ``require_all``: a :class:`Factory`'s
    owner may supply it), or a value of the wrong type.

    Returns:
        The keyword arguments, with nested component nodes built.
    """
    params, takes_any = _parameters(obj)
    if params is None:
        return dict(kwargs)
    hints = _type_hints(obj)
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
    if require_all:
        _check_required(params, out, what, path)
    return out


def _parameters(obj: Any) -> tuple[dict[str, inspect.Parameter] | None, bool]:
    """The named parameters of ``obj``'s constructor or signature (``None``: not inspectable),
    and whether it takes ``**kwargs``."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None, True
    params = {
        n: p
        for n, p in sig.parameters.items()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and n != "self"
    }
    return params, any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())


def _check_required(
    params: Mapping[str, inspect.Parameter], given: Mapping[str, Any], what: str, path: str
) -> None:
    missing = [n for n, p in params.items() if p.default is p.empty and n not in given]
    if missing:
        raise RegistryError(
            f"{path}: missing required key{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)} for {what}"
        )


class Factory(Generic[T]):
    """A component's constructor with its recipe arguments, called later by its owner with the
    arguments the owner supplies.

    A constructor parameter annotated ``Factory[Denoiser]`` takes a denoiser node: the registry
    checks the node's keys and types when the recipe is composed, and the owner (the task)
    calls the factory with what it knows, ``factory(dim=32, cond_dim=128)``. Of the supplied
    arguments the component gets those its constructor names; a supplied argument that the
    node also gives must agree with it, so a recipe written before the owner supplied it keeps
    working and a wrong one is caught. A required argument that neither gives is an error
    naming the node.

    In Python, ``Factory(ResMLP, hidden=64)`` makes one by hand.

    Example:
        >>> from zoo.models.denoisers import ResMLP
        >>> make = Factory(ResMLP, hidden=16, blocks=1)
        >>> make(dim=8, cond_dim=0, token_dim=32).dim  # ResMLP takes no token_dim
        8
    """

    def __init__(self, target: Callable[..., T], /, **kwargs: Any) -> None:
        self.target = target
        self.kwargs = kwargs
        self.what = getattr(target, "__qualname__", repr(target))
        self.path = self.what

    def _placed(self, what: str, path: str) -> Factory[T]:
        """Name the node in errors: its component (``denoiser/resmlp``) and its place."""
        self.what, self.path = what, path
        return self

    def takes(self, name: str) -> bool:
        """Whether the component's constructor has a parameter ``name``."""
        params, _ = _parameters(self.target)
        return params is None or name in params

    def __call__(self, **supplied: Any) -> T:
        params, _ = _parameters(self.target)
        kwargs = dict(self.kwargs)
        for name, value in supplied.items():
            if params is not None and name not in params:
                continue
            if name in kwargs and not _same(kwargs[name], value):
                raise RegistryError(
                    f"{self.path}.{name}: the recipe says {kwargs[name]!r} but the task supplies "
                    f"{value!r}; remove {name} from the recipe (the task sets it)"
                )
            kwargs[name] = value
        if params is not None:
            _check_required(params, kwargs, self.what, self.path)
        try:
            return self.target(**kwargs)
        except ZooError:
            raise  # says what to change already
        except _VALUE_ERRORS as exc:  # the constructor refused the values: say where they sit
            raise RegistryError(f"{self.path} ({self.what}): {_first_line(exc)}") from exc

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.kwargs.items())
        return f"Factory({self.what}{', ' if args else ''}{args})"


def _same(a: Any, b: Any) -> bool:
    """Equal values, a list equal to a tuple with the same items."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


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
    if origin is Factory:
        kind = _component_kind(args[0]) if args else None
        if kind is None or isinstance(value, Factory):
            return value
        if isinstance(value, Mapping):
            return _REGISTRIES[kind].factory(value, path)
        raise RegistryError(
            f"{path}: expected {_a(kind)} node (a mapping with `name:`) for {what}, "
            f"got {type(value).__name__} {value!r}"
        )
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


def node_accepts(kind: str, node: Any, parts: Sequence[str]) -> bool:
    """Whether the dotted path ``parts`` names an argument of the ``kind`` component that
    ``node`` names, or of a component node nested in it.

    ``node_accepts("datamodule", {"name": "grasps"}, ["n_surface_samples"])`` holds whether or
    not the node writes the key; nested nodes (``["vae", "encoding", "n_freqs"]``) are followed
    through the constructors' type hints.
    """
    for i, part in enumerate(parts):
        if not isinstance(node, Mapping) or "name" not in node or kind not in _REGISTRIES:
            return False
        try:
            obj = _REGISTRIES[kind].get(str(node["name"]))
        except RegistryError:
            return False
        params, _ = _parameters(obj)
        if params is None or part not in params:
            return False
        if i == len(parts) - 1:
            return True
        hint = _type_hints(obj).get(part)
        options = (
            typing.get_args(hint)
            if typing.get_origin(hint) in (typing.Union, types.UnionType)
            else (hint,)
        )
        options = tuple(
            typing.get_args(a)[0] if typing.get_origin(a) is Factory else a for a in options
        )
        found = [k for k in (_component_kind(a) for a in options) if k]
        if not found:
            return False
        kind, node = found[0], node.get(part)
    return False
