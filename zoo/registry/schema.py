"""Checking a recipe node against a constructor's signature: type hints are the schema.

A parameter annotated with a class that has a ``zoo_kind`` attribute takes a nested node built
from that kind's registry; one annotated ``Factory[that class]`` takes a node checked now and
built later by its owner, with the arguments the owner supplies.
"""

from __future__ import annotations

import difflib
import inspect
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Generic, TypeVar

from zoo.errors import RegistryError, ZooError
from zoo.registry.core import _REGISTRIES, _VALUE_ERRORS, _a, _first_line

T = TypeVar("T")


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
