"""Learning-rate schedules: the factor's values, the scheduler Lightning steps, bad settings."""

from __future__ import annotations

import math

import pytest
import torch

from zoo.errors import RecipeError
from zoo.tasks.lr_schedule import lr_factor, with_lr_schedule


def test_cosine_decays_from_one_to_zero_after_the_warmup():
    total, warmup = 20, 5
    factors = [lr_factor(s, total, "cosine", warmup) for s in range(total + 1)]
    assert factors[:warmup] == pytest.approx([(s + 1) / warmup for s in range(warmup)])
    assert factors[warmup] == pytest.approx(1.0)
    halfway = warmup + (total - warmup) / 2
    assert lr_factor(int(halfway), total, "cosine", warmup) == pytest.approx(
        0.5 * (1 + math.cos(math.pi * (int(halfway) - warmup) / (total - warmup)))
    )
    assert factors[-1] == pytest.approx(0.0, abs=1e-12)
    assert all(a >= b for a, b in zip(factors[warmup:], factors[warmup + 1 :], strict=False))


def test_constant_is_one_after_the_warmup():
    assert [lr_factor(s, 10, "constant", 2) for s in range(4)] == [0.5, 1.0, 1.0, 1.0]


def test_the_scheduler_reaches_zero_at_the_last_step():
    param = torch.nn.Parameter(torch.zeros(1))
    optimizer = torch.optim.SGD([param], lr=0.1)
    config = with_lr_schedule(optimizer, 10, "cosine")
    scheduler = config["lr_scheduler"]["scheduler"]
    assert config["lr_scheduler"]["interval"] == "step"
    assert optimizer.param_groups[0]["lr"] == pytest.approx(0.1)
    for _ in range(10):
        optimizer.step()
        scheduler.step()
    assert optimizer.param_groups[0]["lr"] == pytest.approx(0.0, abs=1e-12)


def test_constant_without_warmup_is_the_bare_optimizer():
    optimizer = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=0.1)
    assert with_lr_schedule(optimizer, math.inf, "constant") is optimizer


def test_bad_settings_name_what_to_change():
    optimizer = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=0.1)
    with pytest.raises(RecipeError, match="trainer.max_steps"):
        with_lr_schedule(optimizer, math.inf, "cosine")
    with pytest.raises(RecipeError, match="lr_schedule"):
        with_lr_schedule(optimizer, 10, "linear")
    with pytest.raises(RecipeError, match="warmup_steps"):
        with_lr_schedule(optimizer, 10, "cosine", -1)
