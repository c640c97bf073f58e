"""A system from outside zoo: a plugin distribution (``tests/fixtures/tinyline/``) with a task, a
datamodule, a sampler and a recipe, installed by its entry points alone. ``zoo list``, ``zoo
fit``, ``zoo eval``, ``zoo sample`` and ``zoo compare`` work on it with no change to zoo."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, make_distribution, zoo_in_process

from zoo.registry import reset_discovery

PLUGIN = REPO / "tests" / "fixtures" / "tinyline"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The distribution installed into a folder of its own (its package and its entry points,
    as pip would lay them out) and on ``sys.path`` for this module's tests."""
    site = tmp_path_factory.mktemp("site")
    shutil.copytree(PLUGIN / "tinyline", site / "tinyline")
    # the entry points of its pyproject.toml, as pip writes them into entry_points.txt
    declared = re.findall(
        r'^"([\w/]+)" = "([\w.:]+)"$', (PLUGIN / "pyproject.toml").read_text(), re.M
    )
    assert len(declared) == 3
    make_distribution(site, "tinyline", "\n".join(f"{k} = {v}" for k, v in declared), None)
    sys.path.insert(0, str(site))
    reset_discovery()
    yield site
    sys.path.remove(str(site))
    for name in [m for m in sys.modules if m.split(".")[0] == "tinyline"]:
        del sys.modules[name]
    reset_discovery()


def zoo(site: Path, home: Path, *args: str) -> subprocess.CompletedProcess:
    """``zoo *args`` in this process with ZOO_HOME ``home`` (the plugin found on ``sys.path``
    like any installed distribution)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ZOO_HOME", str(home))
        return zoo_in_process(*args)


@pytest.fixture(scope="module")
def fitted(site, tmp_path_factory) -> tuple[Path, dict]:
    home = tmp_path_factory.mktemp("home")
    done = zoo(site, home, "fit", str(PLUGIN / "recipes" / "line.yaml"))
    assert done.returncode == 0, done.stderr
    (metrics,) = (home / "runs" / "line").glob("*/metrics.json")
    return home, json.loads(metrics.read_text())


def test_zoo_list_names_the_plugins_components_and_their_distribution(site, tmp_path):
    done = zoo(site, tmp_path, "list", "*/line")
    assert done.returncode == 0, done.stderr
    rows = done.stdout.splitlines()
    assert [r.split()[0] for r in rows] == ["datamodule/line", "sampler/line", "task/line"]
    assert all("plugin tinyline 0.1.0" in r for r in rows)


def test_zoo_fit_trains_and_tables_the_plugins_system(fitted):
    _, metrics = fitted
    table = metrics["metrics"]
    assert metrics["row"] == "model" and metrics["higher_is_better"] == {"mse": False}
    for split in ("val", "test"):  # the line is learned: far below the mean's error
        assert table[f"{split}/model/mse"] < 0.1 * table[f"{split}/mean/mse"]


def test_the_plugins_pictures_are_drawn_after_the_evaluation(fitted):
    home, metrics = fitted
    (picture,) = (home / "runs" / "line").glob("*/pictures/line.png")
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_zoo_eval_gives_the_fits_metrics(site, fitted, tmp_path):
    home, metrics = fitted
    out = tmp_path / "eval.json"
    done = zoo(site, home, "eval", metrics["checkpoint"], "--json", str(out))
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["metrics"] == metrics["metrics"]


def test_zoo_sample_hands_the_checkpoint_to_the_plugins_sampler(site, fitted, tmp_path):
    home, metrics = fitted
    out = tmp_path / "samples"
    args = ["sample", metrics["checkpoint"], "--x", "0.5", "--x", "-1", "--out", str(out)]
    done = zoo(site, home, *args)
    assert done.returncode == 0, done.stderr
    assert f"wrote {out / 'line.json'}" in done.stdout
    line = json.loads((out / "line.json").read_text())
    assert line["y"] == pytest.approx([1.0, -2.0], abs=0.1)  # the data's slope is 2
    helped = zoo(site, home, "sample", metrics["checkpoint"], "--help")
    assert helped.returncode == 0 and "--x X" in helped.stdout and "fitted line" in helped.stdout


def test_zoo_sample_refuses_an_option_the_sampler_does_not_declare(site, fitted, tmp_path):
    home, metrics = fitted
    done = zoo(site, home, "sample", metrics["checkpoint"], "--mesh", "a.obj")
    assert done.returncode == 2
    assert re.search(r"zoo: error: .*unrecognized arguments: --mesh", done.stderr), done.stderr


def test_zoo_compare_tables_the_plugins_run(site, fitted, tmp_path):
    home, metrics = fitted
    out = tmp_path / "compare"
    run = str(Path(metrics["checkpoint"]).parents[1])
    done = zoo(site, home, "compare", run, "--out", str(out))
    assert done.returncode == 0, done.stderr
    table = (tmp_path / "compare.md").read_text()
    assert "mse" in table and "test" in table
