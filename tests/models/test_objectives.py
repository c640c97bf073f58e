"""Objectives (flow matching, DDPM, EDM, regression) against independent computations."""

from __future__ import annotations

import math

import pytest
import torch

from zoo.errors import RegistryError
from zoo.models.denoisers import ResMLP
from zoo.models.objectives import DDPM, EDM, FlowMatching, Objective, Regression
from zoo.registry import OBJECTIVES


def cosine_alpha_bar(T: int, s: float = 0.008, max_beta: float = 0.999) -> list[float]:
    """``alpha_bar_0..T`` of the cosine schedule with clipped betas, in plain Python floats."""
    f = [math.cos((k / T + s) / (1 + s) * math.pi / 2) ** 2 for k in range(T + 1)]
    out = [1.0]
    for k in range(1, T + 1):
        beta = min(1 - f[k] / f[k - 1], max_beta)
        out.append(out[-1] * (1 - beta))
    return out


class DDPMOracle(torch.nn.Module):
    """The exact eps or v of ``x_k`` for a single data point ``x1_star``."""

    def __init__(self, x1_star: torch.Tensor, T: int, prediction: str) -> None:
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.x1, self.T, self.prediction = x1_star, T, prediction
        self.alpha_bar = torch.tensor(cosine_alpha_bar(T), dtype=torch.float64)

    def forward(self, x, t, cond):
        a = self.alpha_bar[(t.double() * self.T).round().long()][:, None]
        x = x.double()
        eps = (x - a.sqrt() * self.x1) / (1 - a).sqrt()
        out = eps if self.prediction == "eps" else a.sqrt() * eps - (1 - a).sqrt() * self.x1
        return out.float()


class EDMOracle(torch.nn.Module):
    """The F that makes ``D(x; sigma) = x1_star``, from the inputs ``c_in x`` and ``t``."""

    def __init__(self, x1_star: torch.Tensor, sigma_min: float, sigma_max: float) -> None:
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.x1, self.lo, self.hi = x1_star, math.log(sigma_min), math.log(sigma_max)

    def forward(self, x_in, t, cond):
        sigma = torch.exp(self.lo + t * (self.hi - self.lo))[:, None]
        x = x_in * (sigma**2 + 1).sqrt()  # sigma_data = 1
        c_skip, c_out = 1 / (sigma**2 + 1), sigma / (sigma**2 + 1).sqrt()
        return (self.x1 - c_skip * x) / c_out


# -- DDPM ------------------------------------------------------------------------------------------


def test_ddpm_alphas_cumprod_is_the_closed_form_cosine_schedule():
    T, s = 1000, 0.008
    ddpm = DDPM(timesteps=T)
    f = [math.cos((k / T + s) / (1 + s) * math.pi / 2) ** 2 for k in range(T + 1)]
    closed = torch.tensor([fk / f[0] for fk in f[:T]])  # beta_T is clipped, the rest are not
    assert ddpm.alphas_cumprod.shape == (T + 1,)
    assert torch.allclose(ddpm.alphas_cumprod[:T], closed.float(), rtol=1e-4, atol=1e-9)
    assert ddpm.betas.max() <= 0.999 + 1e-7 and ddpm.betas[T] == pytest.approx(0.999)
    assert ddpm.alphas_cumprod[T] == pytest.approx(closed[T - 1].item() * 0.001, rel=1e-4)


def test_ddpm_targets_on_a_hand_computed_pair():
    # s = 0, T = 2: f = (1, 1/2, 0), so alpha_bar_1 = 1/2, and beta_2 = 1 clipped to 0.999.
    ddpm = DDPM(timesteps=2, cosine_s=0.0)
    assert ddpm.alphas_cumprod[1].item() == pytest.approx(0.5)
    assert ddpm.alphas_cumprod[2].item() == pytest.approx(0.0005)
    x1, eps, k = torch.tensor([[2.0]]), torch.tensor([[4.0]]), torch.tensor([1])
    t, xk, target = ddpm.pair(x1, eps, k)
    r = math.sqrt(0.5)
    assert t.item() == 0.5 and xk.item() == pytest.approx(6 * r) and target.item() == 4.0
    _, _, v = DDPM(timesteps=2, cosine_s=0.0, prediction="v").pair(x1, eps, k)
    assert v.item() == pytest.approx(r * 4 - r * 2)


def test_ddpm_v_prediction_recovers_the_data():
    ddpm = DDPM(timesteps=100, prediction="v")
    x1, eps, k = torch.randn(6, 3), torch.randn(6, 3), torch.randint(1, 101, (6,))
    _, xk, v = ddpm.pair(x1, eps, k)
    a = ddpm.alphas_cumprod[k][:, None]
    assert torch.allclose(a.sqrt() * xk - (1 - a).sqrt() * v, x1, atol=1e-5)


@pytest.mark.parametrize("prediction", ["eps", "v"])
@pytest.mark.parametrize("sampler", ["ddim", "ancestral"])
def test_ddpm_samplers_end_at_the_data_with_an_oracle(prediction, sampler):
    torch.manual_seed(0)
    x1_star = torch.tensor([[0.7, -1.3, 2.0]])
    ddpm = DDPM(timesteps=1000, prediction=prediction, sampler=sampler)
    out = ddpm.sample(DDPMOracle(x1_star, 1000, prediction), None, 50, shape=(4, 3))
    assert torch.allclose(out, x1_star.expand(4, 3), atol=1e-3)


def test_ddpm_uses_a_given_source_as_its_noise():
    ddpm = DDPM(timesteps=10)
    x1, x0 = torch.randn(3, 2), torch.randn(3, 2)
    net = DDPMOracle(x1, 10, "eps")
    torch.manual_seed(0)
    assert ddpm.loss(net, x1, None, x0=x0).item() < 1e-8  # the oracle knows x1 and x0 is its eps


@pytest.mark.parametrize("steps", [0, 1001])
def test_ddpm_bad_steps_say_what_to_change(steps):
    net = ResMLP(dim=2, hidden=8, blocks=1)
    with pytest.raises(ValueError, match=r"between 1 and timesteps=1000.*objective.timesteps"):
        DDPM().sample(net, None, steps, shape=(2, 2))


# -- EDM -------------------------------------------------------------------------------------------


def test_edm_preconditioning_at_sigma_data_and_loss_weight():
    sd = 0.5
    edm = EDM(sigma_data=sd)
    c_skip, c_out, c_in, c_noise = edm.precondition(torch.tensor(sd))
    assert c_skip.item() == pytest.approx(0.5)
    assert c_out.item() == pytest.approx(sd / math.sqrt(2))
    assert c_in.item() == pytest.approx(1 / (sd * math.sqrt(2)))
    assert c_noise.item() == pytest.approx(math.log(sd) / 4)
    sigma = torch.tensor([0.1, 3.0])
    lam = torch.tensor([(s**2 + sd**2) / (s * sd) ** 2 for s in (0.1, 3.0)])
    assert torch.allclose(edm.loss_weight(sigma), lam)
    _, c_out, _, _ = edm.precondition(sigma)  # lambda is 1 / c_out^2: unit-weighted F target
    assert torch.allclose(edm.loss_weight(sigma) * c_out**2, torch.ones(2))


def test_edm_time_and_sigma_schedule():
    edm = EDM(sigma_min=0.002, sigma_max=80.0, rho=7.0)
    t = edm.time(torch.tensor([0.002, 80.0, math.sqrt(0.002 * 80.0)]))
    assert torch.allclose(t, torch.tensor([0.0, 1.0, 0.5]), atol=1e-6)
    sig = edm.sigmas(5)
    assert len(sig) == 6 and sig[0].item() == pytest.approx(80.0) and sig[-1] == 0
    assert sig[4].item() == pytest.approx(0.002, rel=1e-4)
    mid = (80.0 ** (1 / 7) + 0.5 * (0.002 ** (1 / 7) - 80.0 ** (1 / 7))) ** 7
    assert sig[2].item() == pytest.approx(mid, rel=1e-5)
    assert (sig[1:] < sig[:-1]).all()
    assert edm.sigmas(1).tolist() == [80.0, 0.0]


@pytest.mark.parametrize("steps", [1, 2, 18])
def test_edm_heun_sampler_ends_at_the_data_with_an_oracle(steps):
    torch.manual_seed(0)
    x1_star = torch.tensor([[0.7, -1.3, 2.0]])
    edm = EDM()
    out = edm.sample(EDMOracle(x1_star, 0.002, 80.0), None, steps, shape=(4, 3))
    assert torch.allclose(out, x1_star.expand(4, 3), atol=1e-3)


def test_edm_bad_steps_say_what_to_change():
    with pytest.raises(ValueError, match="steps must be >= 1.*sample_steps"):
        EDM().sample(ResMLP(dim=2, hidden=8, blocks=1), None, 0, shape=(2, 2))


# -- regression ------------------------------------------------------------------------------------


def test_regression_samples_the_network_on_zeros_deterministically():
    torch.manual_seed(0)
    net = ResMLP(dim=4, cond_dim=2, hidden=16, blocks=1)
    for p in net.parameters():  # leave the zero init of the output layer behind
        torch.nn.init.normal_(p, std=0.3)
    cond = torch.randn(3, 2)
    reg = Regression()
    a = reg.sample(net, cond, 1, x0=torch.randn(3, 4))
    b = reg.sample(net, cond, 50, shape=(3, 4))
    expected = net(torch.zeros(3, 4), torch.zeros(3), cond)
    assert torch.equal(a, b) and torch.allclose(a, expected)
    assert reg.loss(net, expected, cond).item() < 1e-12


# -- every objective trains a denoiser -------------------------------------------------------------

POINTS = torch.tensor([[1.0, 1.0, -1.0, -1.0], [-1.0, 1.0, 1.0, -1.0]])


@pytest.mark.parametrize(
    "objective",
    [
        FlowMatching(),
        DDPM(prediction="eps", sampler="ddim"),
        DDPM(prediction="eps", sampler="ancestral"),
        DDPM(prediction="v", sampler="ddim"),
        DDPM(prediction="v", sampler="ancestral"),
        EDM(),
        Regression(),
    ],
    ids=[
        "flow_matching",
        "ddpm-eps-ddim",
        "ddpm-eps-ancestral",
        "ddpm-v-ddim",
        "ddpm-v-ancestral",
        "edm",
        "regression",
    ],
)
def test_every_objective_trains_a_resmlp_on_two_points(objective):
    """A condition (one-hot) picks one of two points; samples must land near it."""
    torch.manual_seed(0)
    net = ResMLP(dim=4, cond_dim=2, hidden=32, blocks=2)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    losses = []
    for _ in range(150):
        idx = torch.randint(0, 2, (64,))
        loss = objective.loss(net, POINTS[idx], torch.nn.functional.one_hot(idx, 2).float())
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert sum(losses[-10:]) < 0.5 * sum(losses[:10])
    idx = torch.arange(64) % 2
    x = objective.sample(net, torch.nn.functional.one_hot(idx, 2).float(), 20, shape=(64, 4))
    err, other = (x - POINTS[idx]).norm(dim=1), (x - POINTS[1 - idx]).norm(dim=1)
    assert x.shape == (64, 4) and err.median() < 0.5  # the points are 2.8 apart
    assert (err < other).float().mean() >= 0.9  # nearly every sample is nearer the chosen point


# -- registry --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("node", "cls"),
    [
        ({"name": "flow_matching", "sampler": "heun"}, FlowMatching),
        ({"name": "ddpm", "prediction": "v", "timesteps": 100}, DDPM),
        ({"name": "edm", "sigma_data": 0.5}, EDM),
        ({"name": "regression"}, Regression),
    ],
)
def test_registry_builds_each_objective_by_name(node, cls):
    obj = OBJECTIVES.build(node, "task.objective")
    assert isinstance(obj, cls) and isinstance(obj, Objective)
    assert set(OBJECTIVES.names()) >= {"flow_matching", "ddpm", "edm", "regression"}


def test_registry_refuses_a_bad_objective_option():
    with pytest.raises(RegistryError, match="task.objective.prediction.*'eps', 'v'"):
        OBJECTIVES.build({"name": "ddpm", "prediction": "x0"}, "task.objective")
    with pytest.raises(RegistryError, match="timesteps must be >= 1"):
        OBJECTIVES.build({"name": "ddpm", "timesteps": 0}, "task.objective")


def test_flow_matching_refuses_a_sampler_it_does_not_have():
    with pytest.raises(ValueError, match="sampler must be 'euler' or 'heun', got 'rk4'"):
        FlowMatching(sampler="rk4")  # type: ignore[arg-type]


@pytest.mark.parametrize("objective", [FlowMatching(), DDPM(timesteps=20), EDM(), Regression()])
def test_every_objective_trains_and_samples_latents_of_any_shape(objective):
    """A (B, C, H, W) latent goes through loss and sampling as a vector does; the condition
    reaches the denoiser as it was given."""
    seen = []

    class Half(torch.nn.Module):
        def forward(self, x, t, cond):
            seen.append(cond)
            return x * 0.5

    net = Half()
    x1 = torch.randn(3, 2, 4, 5)
    cond = object()
    assert objective.loss(net, x1, cond).shape == ()
    samples = objective.sample(net, cond, steps=4, shape=(3, 2, 4, 5))
    assert samples.shape == (3, 2, 4, 5) and torch.isfinite(samples).all()
    assert seen and all(c is cond for c in seen)
