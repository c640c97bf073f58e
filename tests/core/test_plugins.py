"""Plugins: a package with an entry point registers a component that a recipe then uses."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import TINY, ZOO, make_distribution, tiny, zoo_env

from zoo.errors import RegistryError
from zoo.recipe import load_recipe
from zoo.registry import ENCODINGS, kinds, list_entries, registry, reset_discovery
from zoo.runs import fit

PLUGIN_CODE = '''
import torch
from zoo.models.encodings import PositionalEncoding


class PlugFourier(PositionalEncoding):
    """Random Fourier features, as a third party would write them."""

    def __init__(self, n_features: int = 8, scale: float = 2.0, in_features: int = 3) -> None:
        super().__init__(in_features)
        self.register_buffer("B", torch.randn(in_features, n_features) * scale)
        self.out_features = 2 * n_features

    def forward(self, x):
        proj = 2 * torch.pi * x @ self.B
        return torch.cat([proj.sin(), proj.cos()], dim=-1)
'''


# A denoiser as docs/PLUGINS.md has a new user write it: it names the sizes it needs and the
# task supplies them; the recipe node names only the architecture.
DENOISER_CODE = """
import torch
from torch import nn
from zoo.models.denoisers import Denoiser


class PlugNet(Denoiser):
    def __init__(self, dim: int, cond_dim: int, hidden: int = 32) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(dim + cond_dim + 1, hidden), nn.SiLU(), nn.Linear(hidden, dim)
        )

    def forward(self, x, t, cond):
        return self.net(torch.cat([x, cond.pooled, t[:, None]], dim=-1))
"""

# A plugin that declares a kind of its own and one component of it.
KIND_CODE = """
from torch import nn


class Sampler(nn.Module):
    zoo_kind = "grasp_sampler"


class TinySampler(Sampler):
    def __init__(self, width: int = 4) -> None:
        super().__init__()
        self.layer = nn.Linear(width, width)
"""


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    site = tmp_path / "site"
    make_distribution(
        site, "plugfourier", "encoding/plug_fourier = plugfourier:PlugFourier", PLUGIN_CODE
    )
    make_distribution(site, "plugnet", "denoiser/plug_net = plugnet:PlugNet", DENOISER_CODE)
    make_distribution(
        site,
        "gankind",
        "kind/grasp_sampler = gankind:Sampler\ngrasp_sampler/tiny = gankind:TinySampler",
        KIND_CODE,
    )
    make_distribution(
        site,
        "brokenplug",
        "encoding/broken = brokenplug:Nothing",
        "raise ImportError('needs libfoo')\n",
    )
    monkeypatch.syspath_prepend(str(site))
    reset_discovery()
    yield site
    for name in ("plugfourier", "plugnet", "gankind"):
        sys.modules.pop(name, None)
    monkeypatch.undo()
    reset_discovery()


def test_plugin_is_listed_with_its_source_before_import(site):
    entry = next(e for e in list_entries("encoding/*") if e.name == "plug_fourier")
    assert entry.source == "plugin plugfourier 0.1.0"
    assert entry.target == "plugfourier:PlugFourier"
    assert "plugfourier" not in sys.modules


def test_recipe_uses_plugin_component_and_checkpoint_reloads(site):
    import zoo

    recipe = load_recipe(
        "recipes/vae_occupancy.yaml",
        [*TINY, "task.vae.encoding={name: plug_fourier, n_features: 4}"],
    )
    result = fit(recipe)
    assert "plugfourier" in sys.modules
    task = zoo.load(result.run.best_checkpoint)
    assert type(task.vae.encoding).__name__ == "PlugFourier" and task.vae.encoding.out_features == 8


def test_plugin_that_fails_to_import_is_named(site):
    with pytest.raises(
        RegistryError,
        match=r"plugin encoding/broken \(plugin brokenplug 0.1.0, entry point brokenplug:Nothing\) failed to import: ImportError: needs libfoo",
    ):
        ENCODINGS.get("broken")


def test_zoo_list_cli_shows_plugins_and_zoo_plugins_0_hides_them(site, zoo_home):
    env = {**zoo_env(zoo_home), "PYTHONPATH": str(site)}
    out = subprocess.run([ZOO, "list", "encoding/*"], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert "encoding/plug_fourier" in out.stdout and "plugin plugfourier 0.1.0" in out.stdout
    assert (
        "encoding/sinusoidal" in out.stdout
        and "zoo.models.encodings:SinusoidalEncoding" in out.stdout
    )
    out = subprocess.run(
        [ZOO, "list", "encoding/*"], capture_output=True, text=True, env={**env, "ZOO_PLUGINS": "0"}
    )
    assert "plug_fourier" not in out.stdout and "encoding/sinusoidal" in out.stdout


def test_zoo_list_shows_a_plugin_target_without_importing_it(tmp_path, monkeypatch, capsys):
    # plugins are code by design: `zoo list` says what each would import, and imports nothing
    from zoo.cli import main

    marker = tmp_path / "imported"
    code = f"open({str(marker)!r}, 'w').close()\nraise RuntimeError('imported by zoo list')\n"
    make_distribution(tmp_path / "site", "loudplug", "denoiser/loud = loudplug.nets:Loud", code)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reset_discovery()
    try:
        assert main(["list"]) == 0
        line = next(x for x in capsys.readouterr().out.splitlines() if "denoiser/loud" in x)
        assert "plugin loudplug 0.1.0" in line and line.endswith("loudplug.nets:Loud")
    finally:
        monkeypatch.undo()
        reset_discovery()
    assert not marker.exists() and "loudplug" not in sys.modules


def test_a_plugin_denoiser_without_sizes_trains_in_the_main_jobs_flow_stage(site):
    """The recipe node names the plugin and its own settings only: the task supplies the
    latent size (dim) and the condition's width (cond_dim)."""
    import zoo

    path = "recipes/cond_fm_contacts_warm.yaml"
    node = "task.denoiser={name: plug_net, hidden: 16}"
    result = fit(load_recipe(path, [*tiny(path, pictures=False), node]))
    assert "plugnet" in sys.modules and result.metrics["steps"] == 3
    assert result.metrics["metrics"]["test/flow_warm/iou"] >= 0
    task = zoo.load(result.run.best_checkpoint)
    assert type(task.denoiser).__name__ == "PlugNet"
    assert task.denoiser.net[0].in_features == 32 + 128 + 1  # the VAE's latent, the condition


def test_a_plugin_declares_a_kind_and_a_component_of_it(site, capsys):
    from zoo.cli import main

    kind = "grasp_sampler"
    assert kind in kinds() and registry(kind).source == "plugin gankind 0.1.0"
    entry = next(e for e in list_entries(kind) if e.name == "tiny")
    assert entry.target == "gankind:TinySampler" and "gankind" not in sys.modules
    sampler = registry(kind).build({"name": "tiny", "width": 3})
    assert sampler.layer.in_features == 3
    assert main(["list", "--kinds"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith(kind))
    assert "plugin gankind 0.1.0" in line and line.endswith("gankind:Sampler")


def test_an_entry_point_of_an_undeclared_kind_says_how_to_declare_it(tmp_path, monkeypatch):
    make_distribution(tmp_path / "site", "oddplug", "critic/patch = oddplug:Patch", "")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reset_discovery()
    try:
        with pytest.raises(RegistryError, match="with an entry point named kind/critic"):
            list_entries()
    finally:
        monkeypatch.undo()
        reset_discovery()
    assert "critic" not in kinds()
