"""The registry: names, duplicates, lookups and building from a config."""

from __future__ import annotations

from typing import Literal

import pytest

from zoo.errors import RegistryError
from zoo.registry import ENCODINGS, Registry, list_entries, natural_key, registry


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
    from zoo.recipe import load_recipe
    from zoo.registry import accepts_key

    cfg = load_recipe("recipes/cond_fm_contacts_warm.yaml").cfg
    assert accepts_key(cfg, "data.n_surface_samples")  # a default the recipe does not write
    assert accepts_key(cfg, "task.denoiser.dropout")
    assert accepts_key(cfg, "task.objective.sigma_min")
    assert accepts_key(cfg, "requires.vae.task.vae.encoding.include_input")
    assert not accepts_key(cfg, "task.denoiser.dropuot")
    assert not accepts_key(cfg, "task.objective.sigma_max")  # flow matching has none
    assert not accepts_key(cfg, "nothing.at_all")
