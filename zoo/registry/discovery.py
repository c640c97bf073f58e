"""Finding components without importing them: zoo's own from the generated index, plugins
from their entry points (group ``zoo.plugins``), and importing one when it is first used."""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterator
from importlib import metadata

from zoo.errors import RegistryError
from zoo.registry.core import _REGISTRIES, ENTRY_POINT_GROUP, INDEX_COMMAND, KIND, Entry, Registry

_discovered = False


def _discover() -> None:
    """Register zoo's own components from the index, then every plugin kind and component from
    the entry points, all without importing them."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    from zoo.registry.component_index import COMPONENTS

    for kind, names in COMPONENTS.items():
        if kind not in _REGISTRIES:
            raise RegistryError(
                f"zoo/registry/component_index.py names the kind {kind!r}, which zoo does not have; "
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
            f"zoo/registry/component_index.py says {module} registers {entry.full_name}, but importing "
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
