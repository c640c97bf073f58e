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

zoo's own components are listed in the generated :mod:`zoo.registry.component_index` (``python -m
zoo.registry.component_index`` writes it; a test checks that it is current), so zoo knows every name,
zoo's and the plugins', and what it would import, without importing anything. A component's
module is imported when its name is first asked for; a plugin that fails to import is reported
with its distribution and entry point. ``ZOO_PLUGINS=0`` switches plugin discovery off.

:meth:`Registry.build` checks a config against the constructor's signature before calling it:
type hints are the schema. A parameter whose annotation is a class with a ``zoo_kind`` attribute
takes a nested node (a mapping with ``name:``) that is built from that kind's registry; one
annotated ``Factory[that class]`` takes a node that is checked now and built later by its owner,
with the arguments the owner supplies (a task supplies its denoiser's sizes).

The package imports nothing heavy (no torch) so that listing and error messages stay fast. Its
modules: :mod:`~zoo.registry.core` (:class:`Registry`, :class:`Entry`), :mod:`~zoo.registry.kinds`
(zoo's kinds, lookups), :mod:`~zoo.registry.discovery` (the index and the entry points),
:mod:`~zoo.registry.schema` (checking a node against a signature), :mod:`~zoo.registry.index`
(writing the index).
"""

from zoo.errors import RegistryError
from zoo.registry.core import ENTRY_POINT_GROUP, INDEX_COMMAND, KIND, Entry, Registry
from zoo.registry.discovery import reset_discovery
from zoo.registry.index import scan_builtin_components, write_component_index
from zoo.registry.kinds import (
    CONDITIONERS,
    DATAMODULES,
    DENOISERS,
    DISCRIMINATORS,
    ENCODINGS,
    FEATURE_EXTRACTORS,
    GENERATORS,
    GRASP_EVALUATORS,
    METRICS,
    OBJECTIVES,
    SAMPLERS,
    TACTILE_CODES,
    TASKS,
    VAES,
    kind_registries,
    kinds,
    list_entries,
    lookup,
    natural_key,
    registry,
)
from zoo.registry.schema import Factory, check_arguments, node_accepts

__all__ = [
    "CONDITIONERS", "DATAMODULES", "DENOISERS", "DISCRIMINATORS", "ENCODINGS", "ENTRY_POINT_GROUP",
    "FEATURE_EXTRACTORS", "GENERATORS", "GRASP_EVALUATORS", "INDEX_COMMAND", "KIND", "METRICS",
    "OBJECTIVES", "SAMPLERS", "TACTILE_CODES", "TASKS", "VAES", "Entry", "Factory", "Registry", "RegistryError",
    "check_arguments", "kind_registries", "kinds", "list_entries", "lookup", "natural_key",
    "node_accepts", "registry", "reset_discovery", "scan_builtin_components",
    "write_component_index",
]  # fmt: skip
