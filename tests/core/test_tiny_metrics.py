"""Each system's main recipe, fitted at tiny size in a fresh process, gives the committed
``metrics`` dict exactly: a reorganisation of zoo's modules changes no result.

``tests/fixtures/tiny_metrics.json`` was written by ``python tests/fixtures/tiny_runs.py
metrics`` at the commit before the systems moved into ``zoo/systems/``; two such runs in fresh
processes gave equal dicts (``==``). A change that means to alter results regenerates it in a
commit that says why (the shape-from-grasp and vision-to-touch values were written again when their data
got test splits). They are compared to float32 rounding (``assert_same_metrics``). On another CPU the
kernels round in another order, and a tiny GAN's or video model's training drifts far from
those digits (MAE 10-20% off): vision to touch and the world model were written again on the
CI machine's CPU (AMD EPYC) when that happened.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import assert_same_metrics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))
from tiny_runs import MAIN_RECIPES, fit_tiny  # noqa: E402

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "tiny_metrics.json"


@pytest.mark.slow
@pytest.mark.parametrize("system", sorted(MAIN_RECIPES))
def test_a_main_recipe_at_tiny_size_gives_the_committed_metrics(system):
    committed = json.loads(FIXTURE.read_text())[system]
    with tempfile.TemporaryDirectory() as home:
        metrics = fit_tiny(MAIN_RECIPES[system], Path(home))["metrics"]
    assert_same_metrics(metrics, committed, system)
