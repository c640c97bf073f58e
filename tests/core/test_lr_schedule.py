"""Learning-rate schedules and optimisers: the factor's values, the schedulers Lightning steps,
bad settings, and every task taking the same optimiser settings."""

from __future__ import annotations

import math

import pytest
import torch

from zoo.errors import RecipeError
from zoo.tasks.lr_schedule import lr_factor
from zoo.tasks.optimizers import OptimizerSpec, configure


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


def spec(name: str = "model", lr: float = 0.1) -> OptimizerSpec:
    return OptimizerSpec(name, [torch.nn.Parameter(torch.zeros(1))], lr)


def test_the_scheduler_reaches_zero_at_the_last_step():
    config = configure([spec()], "cosine", 0, 10)
    optimizer, scheduler = config["optimizer"], config["lr_scheduler"]["scheduler"]
    assert config["lr_scheduler"]["interval"] == "step"
    assert optimizer.param_groups[0]["lr"] == pytest.approx(0.1)
    for _ in range(10):
        optimizer.step()
        scheduler.step()
    assert optimizer.param_groups[0]["lr"] == pytest.approx(0.0, abs=1e-12)


def test_each_of_several_optimisers_gets_the_schedule_at_its_own_rate():
    configs = configure([spec("critic", 0.2), spec("generator", 0.1)], "constant", 4, math.inf)
    assert len(configs) == 2
    for config, lr in zip(configs, (0.2, 0.1), strict=True):
        assert config["optimizer"].param_groups[0]["lr"] == pytest.approx(lr / 4)  # warmup


def test_constant_without_warmup_is_the_bare_optimizer():
    optimizer = configure([spec()], "constant", 0, math.inf)
    assert isinstance(optimizer, torch.optim.AdamW)
    assert isinstance(configure([spec("a"), spec("b")], "constant", 0, math.inf), list)


def test_bad_settings_name_what_to_change():
    with pytest.raises(RecipeError, match="trainer.max_steps"):
        configure([spec()], "cosine", 0, math.inf)
    with pytest.raises(RecipeError, match="lr_schedule"):
        configure([spec()], "linear", 0, 10)
    with pytest.raises(RecipeError, match="warmup_steps"):
        configure([spec()], "cosine", -1, 10)
    with pytest.raises(RecipeError, match="distinct names"):
        configure([spec(), spec()], "constant", 0, 10)


def test_every_task_takes_a_schedule_and_a_warmup():
    """One rule: ``task.lr_schedule`` and ``task.warmup_steps`` mean the same in every task."""
    import inspect

    from zoo.registry import TASKS

    for name in TASKS.names():
        task = TASKS.get(name)
        if not task.__module__.startswith("zoo."):
            continue  # a plugin's task is its own
        parameters = inspect.signature(task).parameters
        assert {"lr_schedule", "warmup_steps"} <= set(parameters), name
        assert parameters["lr_schedule"].default == "constant", name
        assert parameters["warmup_steps"].default == 0, name
