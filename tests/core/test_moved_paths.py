"""The import paths of zoo 0.1.0 still work for one release, each with a warning naming the new
path, and hand back the new module itself."""

from __future__ import annotations

import importlib
import re
import sys

import pytest
from conftest import REPO

from zoo.moved import MOVED, MOVED_NAMES, REMOVED_IN


def fresh_import(old: str):
    """Import ``old`` as a first import would, whatever this process imported before."""
    for name in [n for n in sys.modules if n == old or n.startswith(old + ".")]:
        del sys.modules[name]
    return importlib.import_module(old)


@pytest.mark.parametrize(
    "old", ["zoo.tasks.grasps.latent_flow", "zoo.datamodules.voxels", "zoo.sampling"]
)
def test_an_old_module_path_warns_and_is_the_new_module(old):
    with pytest.warns(DeprecationWarning, match=re.escape(f"{old} moved to {MOVED[old]}")):
        module = fresh_import(old)
    assert module is importlib.import_module(MOVED[old])
    assert module.__spec__.name == MOVED[old], "the alias took over the module's spec"


def test_the_warning_names_the_release_that_removes_the_old_path():
    with pytest.warns(DeprecationWarning, match=f"goes in zoo {re.escape(REMOVED_IN)}"):
        fresh_import("zoo.geometry.tabletop")


def test_a_class_reached_through_an_old_package_is_the_registered_one():
    from zoo.registry import TASKS

    with pytest.warns(DeprecationWarning):
        fresh_import("zoo.tasks.grasps")
        from zoo.tasks.grasps import LatentFlowTask
    assert LatentFlowTask is TASKS.get("latent_flow")


@pytest.mark.parametrize(("package", "name"), sorted(MOVED_NAMES))
def test_a_name_an_old_package_exported_still_resolves(package, name):
    with pytest.warns(DeprecationWarning, match=f"{package}.{name} moved to"):
        value = getattr(importlib.import_module(package), name)
    assert value is getattr(importlib.import_module(MOVED_NAMES[package, name]), name)


def test_an_unknown_name_of_a_shared_package_is_an_attribute_error():
    import zoo.geometry

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        zoo.geometry.nope  # noqa: B018


def test_every_new_path_imports():
    for new in sorted(set(MOVED.values())):
        importlib.import_module(new)


def test_plugins_md_gives_every_old_and_new_path():
    text = (REPO / "docs" / "PLUGINS.md").read_text()
    missing = [old for old, new in MOVED.items() if f"`{old}` | `{new}`" not in text]
    assert not missing, f"docs/PLUGINS.md lacks the rows of {missing}"
