"""The Table I metrics (entropy of occupancy, spread of the posterior σ) and the encodings."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from zoo.metrics import OccupancyEntropy, PosteriorSigmaSpread
from zoo.models import FourierFeatureEncoding, LearnableEncoding, OccupancyVAE, SinusoidalEncoding


def test_entropy_is_the_mean_binary_entropy_in_nats():
    p = torch.rand(3, 4, 4, 4)
    metric = OccupancyEntropy()
    metric.update(p[:2])
    metric.update(p[2:])
    q = p.double().numpy().ravel()
    expected = np.mean([-(x * math.log(x) + (1 - x) * math.log(1 - x)) for x in q])
    assert float(metric.compute()) == pytest.approx(expected, rel=1e-5)


def test_entropy_refuses_labels():
    with pytest.raises(ValueError, match="probabilities"):
        OccupancyEntropy().update(torch.ones(4, dtype=torch.bool))


def test_sigma_spread_is_the_std_over_dimensions_of_the_mean_sigma():
    logvar = torch.randn(10, 6)
    metric = PosteriorSigmaSpread()
    metric.update(logvar[:4])
    metric.update(logvar[4:])
    sigma = np.exp(0.5 * logvar.double().numpy())
    assert float(metric.compute()) == pytest.approx(np.std(sigma.mean(axis=0)), rel=1e-5)


def test_fourier_features_follow_the_formula_and_are_saved():
    enc = FourierFeatureEncoding(n_features=5, scale=2.0, seed=3)
    x = torch.rand(7, 3) - 0.5
    b = enc.freqs
    angles = 2 * math.pi * x @ b.T
    assert torch.allclose(enc(x), torch.cat([x, angles.sin(), angles.cos()], -1), atol=1e-6)
    assert enc(x).shape[-1] == enc.out_features == 13
    again = FourierFeatureEncoding(n_features=5, scale=2.0, seed=3)
    assert torch.equal(again.freqs, b) and "freqs" in enc.state_dict()


def test_learnable_encoding_starts_as_the_sinusoidal_one_and_trains():
    x = torch.rand(4, 9, 3) - 0.5
    enc = LearnableEncoding(n_freqs=3)
    assert torch.allclose(enc(x), SinusoidalEncoding(n_freqs=3)(x), atol=1e-5)
    vae = OccupancyVAE(latent_dim=4, hidden=16, layers=1, encoding=enc)
    loss = vae.decode(x, torch.zeros(4, 4)).square().mean()
    loss.backward()
    assert enc.weight.grad is not None and enc.weight.grad.abs().sum() > 0
