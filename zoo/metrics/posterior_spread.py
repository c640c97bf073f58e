"""Spread of a VAE posterior's standard deviation over latent dimensions: the paper's
"std(σ/dim)" of Table I."""

from __future__ import annotations

import torch

from zoo.metrics.vector_sets import VectorSetMetric
from zoo.registry import METRICS


@METRICS.register("posterior_sigma_spread")
class PosteriorSigmaSpread(VectorSetMetric):
    """Standard deviation over latent dimensions of the mean posterior ``σ`` of each dimension.

    For posteriors ``q(z | x) = N(mu, diag(σ²))`` of a set of shapes, ``σ̄_d`` is the mean of
    ``σ_d`` over the shapes, and the metric is the (population) standard deviation of
    ``σ̄_1 ... σ̄_D``. The tactile-exploration paper lists it as "std(σ/dim)" without a formula;
    this is zoo's reading: 0 when every dimension is equally certain, large when some dimensions
    carry information (small σ) and others collapsed to the prior (σ near 1).

    ``update(logvar)`` takes posterior log-variances ``(B, D)``.

    Example:
        >>> metric = PosteriorSigmaSpread()
        >>> metric.update(torch.log(torch.tensor([[0.25, 1.0], [0.25, 1.0]])))  # σ = 0.5 and 1
        >>> metric.compute()
        tensor(0.2500)
    """

    higher_is_better = False
    full_state_update = False

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_set_state("sigmas")

    def update(self, logvar: torch.Tensor) -> None:
        if logvar.ndim != 2:
            raise ValueError(f"logvar must be (B, D), got shape {tuple(logvar.shape)}")
        self.append_set("sigmas", (0.5 * logvar.detach().double()).exp())

    def compute(self) -> torch.Tensor:
        sigmas = self.gathered_set("sigmas")
        if len(sigmas) == 0:
            raise ValueError(
                "PosteriorSigmaSpread: no posteriors were added; update before compute"
            )
        return sigmas.mean(dim=0).std(unbiased=False).float()
