"""The interface of training objectives and samplers, registered as ``objective/<name>``.

An objective is a small, framework-free object: it draws a training pair and target, computes
the loss from a denoiser's output, and samples with a chosen number of steps from a chosen
source: Gaussian noise, or a warm start ``x0 = mu_c + sigma * eps`` passed by the caller.
Every objective feeds the denoiser a time ``t`` in [0, 1], so any denoiser trains under any
objective. Latents may have any shape ``(B, ...)``: vectors ``(B, D)``, voxel latents
``(B, C, R, R, R)``, images ``(B, C, H, W)``; the condition goes to the denoiser unchanged.

Which end of ``t`` is the source differs, and each objective's docstring says it: flow
matching starts from the source at ``t = 0``; DDPM and EDM at ``t = 1``.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from zoo.models.item_random import GLOBAL, Random
from zoo.plugin_api import check_method


class Objective(nn.Module):
    """Base class of objectives.

    ``loss(denoiser, x1, cond, x0=None, rng=None) -> ()`` and
    ``sample(denoiser, cond, steps, x0=None, shape=None, rng=None) -> (B, ...)``; ``x1 (B, ...)``
    is data of any shape, ``x0`` the source sample of the same shape (``None``: standard
    Gaussian noise), ``cond`` whatever the denoiser takes (a
    :class:`~zoo.models.condition.Condition`, or ``None``), handed to it unchanged. The
    denoiser sees ``t`` in [0, 1]. Every random number (times, noise, a stochastic sampler's
    steps) is drawn from ``rng`` (:mod:`zoo.models.item_random`; ``None``: torch's global
    generator), so that an evaluation draws each item's numbers from its own key.

    A parameter annotated with this class takes an ``objective`` node in a recipe
    (``objective: {name: ddpm, prediction: v}``).
    """

    zoo_kind = "objective"
    #: the model's name in evaluation tables (``flow_gaussian``, ``ddpm_warm``, ...)
    row_label = "model"
    #: True when sampling ignores the source (a regressor): its table row has no source
    deterministic = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Refuse, in one line, an objective written for plugin API 1 (no ``rng``)."""
        super().__init_subclass__(**kwargs)
        for method in ("loss", "sample"):
            check_method(cls, method, "rng", "objective_rng")

    def loss(
        self,
        denoiser: nn.Module,
        x1: torch.Tensor,
        cond: Any,
        x0: torch.Tensor | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        raise NotImplementedError

    def sample(
        self,
        denoiser: nn.Module,
        cond: Any,
        steps: int,
        x0: torch.Tensor | None = None,
        shape: tuple[int, ...] | None = None,
        rng: Random | None = None,
    ) -> torch.Tensor:
        raise NotImplementedError


def source_noise(
    denoiser: nn.Module,
    x0: torch.Tensor | None,
    shape: tuple[int, ...] | None,
    rng: Random | None = None,
) -> torch.Tensor:
    """``x0`` itself, or standard Gaussian noise of ``shape`` from ``rng`` on the denoiser's
    device."""
    if x0 is not None:
        return x0
    if shape is None:
        raise ValueError("give x0 or the shape of the samples")
    param = next(denoiser.parameters(), None)
    device = param.device if param is not None else None
    dtype = param.dtype if param is not None else None
    return (GLOBAL if rng is None else rng).randn(shape, device, dtype)
