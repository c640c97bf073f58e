"""The plugin API's versions: a plugin written against each documented version, installed as a
plugin author would. Version 2's works; version 1's meets each change in one line naming it and
the section of docs/PLUGINS.md, not a TypeError deep inside a fit."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch
from conftest import make_distribution, tiny, zoo_in_process

from zoo import plugin_api
from zoo.errors import PluginAPIError
from zoo.registry import reset_discovery

RECIPE = "recipes/cond_fm_contacts_warm.yaml"

# What docs/PLUGINS.md had a plugin author write for zoo 0.1.0 (plugin API 1).
VERSION_1 = """
import torch
from torch import nn
from zoo.models.denoisers import Denoiser


class OldMLP(Denoiser):
    def __init__(self, dim: int, cond_dim: int, hidden: int = 16) -> None:
        super().__init__(dim, cond_dim)
        self.net = nn.Linear(dim + cond_dim + 1, dim)

    def forward(self, x, t, cond):
        return self.net(torch.cat([x, cond, t[:, None]], dim=-1))
"""

# The same denoiser for plugin API 2 (docs/PLUGINS.md today).
VERSION_2 = """
import torch
from torch import nn
from zoo.models.denoisers import VectorDenoiser


class NewMLP(VectorDenoiser):
    def __init__(self, dim: int, cond_dim: int = 0, hidden: int = 16) -> None:
        super().__init__(dim, cond_dim)
        self.net = nn.Linear(dim + cond_dim + 1, dim)

    def denoise(self, x, t, pooled):
        return self.net(torch.cat([x, pooled, t[:, None]], dim=-1))
"""


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    site = tmp_path / "site"
    make_distribution(site, "oldplug", "denoiser/old_mlp = oldplug:OldMLP", VERSION_1)
    make_distribution(site, "newplug", "denoiser/new_mlp = newplug:NewMLP", VERSION_2)
    monkeypatch.syspath_prepend(str(site))
    reset_discovery()
    yield site
    for name in ("oldplug", "newplug"):
        sys.modules.pop(name, None)
    monkeypatch.undo()
    reset_discovery()


def expected(change: str, where: str) -> str:
    return str(plugin_api.CHANGES[change].error(where))


def test_a_version_1_denoiser_is_one_line_naming_the_change(site, zoo_home):
    node = "task.denoiser={name: old_mlp}"
    done = zoo_in_process("fit", RECIPE, *tiny(RECIPE, pictures=False), node)
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert expected("denoiser_sizes", "OldMLP") in line
    assert "VectorDenoiser" in line and '"Plugin API versions"' in line


def test_a_version_2_denoiser_trains(site, zoo_home):
    node = "task.denoiser={name: new_mlp}"
    done = zoo_in_process("fit", RECIPE, *tiny(RECIPE, pictures=False), node)
    assert done.returncode == 0, done.stderr


def test_a_version_1_objective_without_rng_is_refused_where_it_is_defined():
    from zoo.models.objectives import Objective

    with pytest.raises(PluginAPIError) as error:

        class OldObjective(Objective):
            def loss(self, denoiser, x1, cond, x0=None):
                return torch.zeros(())

    assert "loss() or sample() without rng is plugin API 1" in str(error.value)


def test_a_version_1_metric_row_without_split_and_row_is_refused():
    from zoo.tasks import EvaluationTableTask

    with pytest.raises(PluginAPIError, match=r"new_metric_row\(\) without \(split, row\)"):

        class OldTable(EvaluationTableTask):
            def new_metric_row(self):
                return torch.nn.Module()


def test_load_submodule_names_what_replaced_it():
    with pytest.raises(
        PluginAPIError, match=r"required_stages\(\), rows of zoo.tasks.RequiredStage"
    ):
        from zoo.checkpoint import load_submodule  # noqa: F401


def test_every_documented_version_has_a_release_and_the_docs_list_it():
    text = (Path(__file__).resolve().parents[2] / "docs" / "PLUGINS.md").read_text()
    assert f"## {plugin_api.SECTION}" in text
    for version, release in plugin_api.RELEASES.items():
        assert f"| {version} | {release} |" in text
    for change in plugin_api.CHANGES.values():
        assert change.old in text
