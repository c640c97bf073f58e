"""The registry: names, duplicates, lookups and building from a config."""

from __future__ import annotations

from typing import Literal

import pytest

from zoo.errors import RegistryError
from zoo.registry import ENCODINGS, Factory, Registry, list_entries, natural_key, registry


class Part:
    zoo_kind = "test_part"

    def __init__(self, size: int = 2) -> None:
        self.size = size


class Whole:
    def __init__(
        self,
        width: int,
        part: Part,
        rate: float = 0.1,
        mode: Literal["a", "b"] = "a",
        sizes: list[int] | None = None,
        label: str | None = None,
    ) -> None:
        self.width, self.part, self.rate, self.mode, self.sizes, self.label = (
            width,
            part,
            rate,
            mode,
            sizes,
            label,
        )


@pytest.fixture(scope="module")
def regs():
    parts, wholes = Registry("test_part"), Registry("test_whole")
    parts.register("small")(Part)
    wholes.register("whole")(Whole)
    return parts, wholes


def test_build_nested_node_and_coerces_int_to_float(regs):
    _, wholes = regs
    obj = wholes.build(
        {"name": "whole", "width": 3, "part": {"name": "small", "size": 5}, "rate": 1}
    )
    assert isinstance(obj.part, Part) and obj.part.size == 5
    assert obj.rate == 1.0 and isinstance(obj.rate, float)


def test_unknown_key_lists_valid_keys_and_closest_match(regs):
    _, wholes = regs
    with pytest.raises(RegistryError) as err:
        wholes.build({"name": "whole", "widht": 3, "part": {"name": "small"}}, path="task.model")
    msg = str(err.value)
    assert "task.model.widht" in msg and "did you mean 'width'" in msg
    assert "valid keys: width, part, rate, mode, sizes, label" in msg


def test_missing_required_key(regs):
    _, wholes = regs
    with pytest.raises(RegistryError, match="missing required key width for test_whole/whole"):
        wholes.build({"name": "whole", "part": {"name": "small"}})


@pytest.mark.parametrize(
    "key, value, expected",
    [
        ("width", "wide", "expected int"),
        ("width", True, "expected int"),
        ("rate", "fast", "expected float"),
        ("mode", "c", "choose one of: 'a', 'b'"),
        ("sizes", [1, "x"], r"sizes\[1\]: expected int"),
        ("label", 3, "expected str"),
        ("part", 7, "expected a test_part node"),
    ],
)
def test_wrong_types_are_reported_with_their_path(regs, key, value, expected):
    _, wholes = regs
    cfg = {"name": "whole", "width": 1, "part": {"name": "small"}, key: value}
    with pytest.raises(RegistryError, match=expected) as err:
        wholes.build(cfg, path="task")
    assert f"task.{key}" in str(err.value)


def test_nested_unknown_key_names_nested_path(regs):
    _, wholes = regs
    with pytest.raises(
        RegistryError,
        match=r"task\.part\.sise: unknown key for test_part/small; did you mean 'size'",
    ):
        wholes.build(
            {"name": "whole", "width": 1, "part": {"name": "small", "sise": 1}}, path="task"
        )


def test_duplicate_names_both_definitions(regs):
    parts, _ = regs

    class Other:
        pass

    with pytest.raises(RegistryError) as err:
        parts.register("small")(Other)
    msg = str(err.value)
    assert "test_part/small" in msg and "test_registry:Part" in msg and "Other" in msg


def test_unknown_name_suggests_closest(regs):
    parts, _ = regs
    with pytest.raises(RegistryError, match="unknown test_part 'smal'; did you mean 'small'"):
        parts.get("smal")


def test_list_filters_with_fnmatch_and_sorts_naturally():
    names = [e.full_name for e in list_entries("encoding/*")]
    assert "encoding/sinusoidal" in names and all(n.startswith("encoding/") for n in names)
    assert [e.full_name for e in list_entries("encoding")] == names
    assert sorted(["unet10", "unet2", "unet1"], key=natural_key) == ["unet1", "unet2", "unet10"]
    assert all(e.source == "zoo" for e in list_entries("vae/*"))


def test_unknown_kind_lists_kinds():
    with pytest.raises(RegistryError, match="kinds: .*denoiser.*encoding"):
        registry("denoisr")


def test_builtin_entry_points_at_its_object():
    entry = next(e for e in ENCODINGS.entries() if e.name == "sinusoidal")
    assert entry.target == "zoo.models.encodings:SinusoidalEncoding"


def test_accepts_key_follows_component_nodes_and_stages():
    from zoo.recipe import accepts_key, load_recipe

    cfg = load_recipe("recipes/cond_fm_contacts_warm.yaml").cfg
    assert accepts_key(cfg, "data.n_surface_samples")  # a default the recipe does not write
    assert accepts_key(cfg, "task.denoiser.dropout")
    assert accepts_key(cfg, "task.objective.sigma_min")
    assert accepts_key(cfg, "requires.vae.task.vae.encoding.include_input")
    assert not accepts_key(cfg, "task.denoiser.dropuot")
    assert not accepts_key(cfg, "task.objective.sigma_max")  # flow matching has none
    assert not accepts_key(cfg, "nothing.at_all")


class Sized:
    """A component whose sizes its owner supplies."""

    zoo_kind = "test_part"

    def __init__(self, dim: int, cond_dim: int = 0, hidden: int = 4) -> None:
        self.dim, self.cond_dim, self.hidden = dim, cond_dim, hidden


class Owner:
    def __init__(self, part: Factory[Part], width: int = 1) -> None:
        self.part, self.width = part, width


@pytest.fixture(scope="module")
def sized(regs):
    parts, wholes = regs
    parts.register("sized")(Sized)
    wholes.register("owner")(Owner)
    return parts, wholes


def test_a_factory_node_is_checked_now_and_built_with_what_its_owner_supplies(sized):
    _, wholes = sized
    owner = wholes.build({"name": "owner", "part": {"name": "sized", "hidden": 8}}, "task")
    assert isinstance(owner.part, Factory)  # not built yet: its sizes are still unknown
    part = owner.part(dim=32, cond_dim=16, token_dim=5)  # token_dim: not one of its parameters
    assert (part.dim, part.cond_dim, part.hidden) == (32, 16, 8)
    with pytest.raises(
        RegistryError, match=r"task\.part\.hidn: unknown key .*did you mean 'hidden'"
    ):
        wholes.build({"name": "owner", "part": {"name": "sized", "hidn": 8}}, "task")
    with pytest.raises(
        RegistryError, match=r"task\.part: missing required key dim for test_part/sized"
    ):
        owner.part(cond_dim=16)


def test_a_supplied_argument_the_recipe_also_gives_must_agree(sized):
    _, wholes = sized
    owner = wholes.build({"name": "owner", "part": {"name": "sized", "dim": 32}}, "task")
    assert owner.part(dim=32).dim == 32  # a recipe written before the owner supplied it
    with pytest.raises(
        RegistryError, match=r"task\.part\.dim: the recipe says 32 but the task supplies 7"
    ):
        owner.part(dim=7)


def test_a_factory_made_in_python_filters_and_builds():
    make = Factory(Sized, hidden=2)
    assert make.takes("cond_dim") and not make.takes("shape")
    assert make(dim=3, shape=(3,)).hidden == 2


def test_the_component_index_lists_every_component_zoo_registers():
    """zoo lists its components from zoo/registry/component_index.py without importing them; the
    index must name exactly what zoo's modules register (regenerate it when this fails)."""
    from zoo.registry import INDEX_COMMAND, scan_builtin_components
    from zoo.registry.component_index import COMPONENTS

    assert scan_builtin_components() == COMPONENTS, f"stale index: run `{INDEX_COMMAND}`"


def test_every_kind_names_a_base_class_of_its_own_kind():
    import importlib

    from zoo.registry import kind_registries

    for reg in (r for r in kind_registries() if r.base):  # this module's test kinds have none
        module, _, name = reg.base.partition(":")
        base = getattr(importlib.import_module(module), name)
        assert getattr(base, "zoo_kind", reg.kind) == reg.kind, reg.kind
