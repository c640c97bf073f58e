"""zoo's kinds of components, one registry each, and looking up any kind and name."""

from __future__ import annotations

import fnmatch
from typing import Any

from zoo.errors import RegistryError
from zoo.registry.core import _REGISTRIES, KIND, Entry, Registry, natural_key
from zoo.registry.discovery import _discover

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
#: ``zoo sample`` of a task's checkpoints, by the task's name
SAMPLERS = Registry("sampler", "zoo.tasks.sampler:Sampler")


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
