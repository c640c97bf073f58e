"""The generic latent-generative core on latents of any shape: a voxel-shaped latent, a toy conv
denoiser that reads condition tokens, every objective."""

from __future__ import annotations

import lightning as L
import numpy as np
import pytest
import torch
from torch import nn
from torch.utils.data import DataLoader

from zoo.errors import RecipeError
from zoo.models.condition import Condition, Conditioner, ConditionSizes
from zoo.models.denoisers import Denoiser, ResMLP
from zoo.models.objectives import DDPM, EDM, FlowMatching, Regression
from zoo.registry import Factory
from zoo.tasks.latent_generative import LatentGenerativeTask, condition_sizes

SHAPE = (4, 8, 8, 8)  # a voxel latent: C = 4 channels of 8^3
N_ITEMS, N_LABELS, TOKEN_DIM = 12, 3, 6


class ToyConvDenoiser(Denoiser):
    """A 3D conv net that adds the masked mean of the condition's tokens to its features, as a
    denoiser a plugin would write: it names only what it needs of the task's sizes."""

    def __init__(self, shape: tuple[int, ...], token_dim: int, width: int = 8) -> None:
        super().__init__()
        channels = shape[0]
        self.inp = nn.Conv3d(channels + 1, width, 3, padding=1)
        self.tokens = nn.Linear(token_dim, width)
        self.out = nn.Conv3d(width, channels, 3, padding=1)
        self.seen: list[Condition] = []

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: Condition) -> torch.Tensor:
        self.seen.append(cond)
        time = t.view(-1, 1, 1, 1, 1).expand(-1, 1, *x.shape[2:]).to(x.dtype)
        mask = cond.mask[..., None].float()
        pooled = (self.tokens(cond.tokens) * mask).sum(1) / mask.sum(1).clamp(min=1)
        h = torch.relu(self.inp(torch.cat([x, time], 1)) + pooled[:, :, None, None, None])
        return self.out(h)


class LabelTokens(Conditioner):
    """One learned token per label, padded to two tokens with a masked slot."""

    batch_keys = ("label",)

    def __init__(self, token_dim: int = TOKEN_DIM) -> None:
        super().__init__()
        self.table = nn.Embedding(N_LABELS, token_dim)
        self.sizes = ConditionSizes(tokens=token_dim)

    def forward(self, batch: dict[str, torch.Tensor]) -> Condition:
        first = self.table(batch["label"])[:, None]
        tokens = torch.cat([first, torch.zeros_like(first)], dim=1)
        mask = torch.tensor([True, False]).expand(len(first), 2)
        return Condition(tokens=tokens, mask=mask)


class VoxelLatentTask(LatentGenerativeTask):
    """The core with its latents given: a specialisation as small as it gets."""

    def __init__(self, latents: torch.Tensor, objective: nn.Module, **kw) -> None:
        super().__init__(
            latent_shape=SHAPE,
            denoiser=Factory(ToyConvDenoiser, width=8),
            objective=objective,
            conditioner=Factory(LabelTokens),
            lr=1e-2,
            **kw,
        )
        self.latents = latents

    def encode_split(self, split: str) -> torch.Tensor:
        return self.latents


def items() -> list[dict[str, torch.Tensor]]:
    return [{"index": torch.tensor(i), "label": torch.tensor(i % N_LABELS)} for i in range(N_ITEMS)]


@pytest.fixture(scope="module")
def latents() -> torch.Tensor:
    channel_means = torch.tensor([3.0, -1.0, 0.0, 10.0]).view(1, 4, 1, 1, 1)
    channel_stds = torch.tensor([0.5, 2.0, 1.0, 4.0]).view(1, 4, 1, 1, 1)
    generator = torch.Generator().manual_seed(0)
    return channel_means + channel_stds * torch.randn(N_ITEMS, *SHAPE, generator=generator)


@pytest.mark.parametrize(
    "objective",
    [FlowMatching(), DDPM(timesteps=50), EDM(), Regression()],
    ids=["flow_matching", "ddpm", "edm", "regression"],
)
def test_the_core_trains_and_samples_voxel_latents_with_a_token_condition(latents, objective):
    L.seed_everything(0, verbose=False)
    task = VoxelLatentTask(latents, objective, sample_steps=3)
    trainer = L.Trainer(
        max_steps=4,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
    )
    trainer.fit(task, DataLoader(items(), batch_size=4, shuffle=True))
    assert trainer.global_step == 4
    assert torch.isfinite(trainer.callback_metrics["train/loss"])
    # standardised per channel: mean and std over the items and the 8^3 positions
    z = latents.numpy()
    np.testing.assert_allclose(
        task.latent_mean.flatten().numpy(), z.mean(axis=(0, 2, 3, 4)), rtol=1e-5, atol=1e-5
    )
    np.testing.assert_allclose(
        task.latent_std.flatten().numpy(), z.std(axis=(0, 2, 3, 4), ddof=1), rtol=1e-4
    )
    assert task.latent_mean.shape == (4, 1, 1, 1)
    # the denoiser saw the tokens and their mask, with the padded slot masked out
    seen = task.denoiser.seen[0]
    assert seen.tokens.shape == (4, 2, TOKEN_DIM) and seen.mask[:, 1].logical_not().all()
    batch = {"index": torch.arange(5), "label": torch.arange(5) % N_LABELS}
    samples = task.generate(batch)
    assert samples.shape == (5, *SHAPE) and torch.isfinite(samples).all()


def test_a_scalar_latent_shape_is_standardised_per_dimension(latents):
    flat = latents.flatten(1)[:, :10]
    task = LatentGenerativeTask(
        latent_shape=(10,),
        denoiser=Factory(ResMLP, hidden=16, blocks=1),
        objective=FlowMatching(),
    )
    task.encode_split = lambda split: flat
    task.on_fit_start()
    assert task.latent_mean.shape == (10,) and torch.allclose(task.latent_mean, flat.mean(0))
    assert torch.allclose(task.latent_std, flat.std(0))
    assert (task.denoiser.dim, task.denoiser.cond_dim) == (10, 0)  # supplied by the task


def test_learning_the_condition_sizes_draws_no_random_numbers():
    torch.manual_seed(3)
    before = torch.get_rng_state()
    assert condition_sizes(Factory(LabelTokens, token_dim=5)) == ConditionSizes(tokens=5)
    assert torch.equal(torch.get_rng_state(), before)


def test_components_are_built_denoiser_first_whatever_the_condition_needs(latents):
    """The denoiser's weights are those it gets when built first after seeding: learning the
    conditioner's sizes beforehand draws nothing, and the conditioner comes after."""
    torch.manual_seed(7)
    task = VoxelLatentTask(latents, FlowMatching())
    torch.manual_seed(7)
    alone = ToyConvDenoiser(SHAPE, TOKEN_DIM, width=8)
    then = LabelTokens()
    for a, b in zip(task.denoiser.parameters(), alone.parameters(), strict=True):
        assert torch.equal(a, b)
    assert torch.equal(task.conditioner.table.weight, then.table.weight)


def test_a_denoiser_that_reads_none_of_the_condition_is_refused(latents):
    with pytest.raises(
        RecipeError, match="reads none of the condition .*tokens.*takes no token_dim"
    ):
        LatentGenerativeTask(
            latent_shape=(10,),
            denoiser=Factory(ResMLP, hidden=16, blocks=1),
            objective=FlowMatching(),
            conditioner=Factory(LabelTokens),
        )


def test_sample_temperature_scales_the_source_at_sampling_only(latents):
    flat = latents.flatten(1)[:, :10]

    def task_at(temperature: float) -> LatentGenerativeTask:
        task = LatentGenerativeTask(
            latent_shape=(10,),
            denoiser=Factory(ResMLP, hidden=16, blocks=1),
            objective=FlowMatching(),
            sample_temperature=temperature,
        )
        for p in task.denoiser.parameters():  # a zero velocity: a sample is its source
            nn.init.zeros_(p)
        task.encode_split = lambda split: flat
        task.on_fit_start()
        return task

    batch = {"index": torch.arange(4)}
    full, half, zero = task_at(1.0), task_at(0.5), task_at(0.0)
    sources = {t: task.normalize(task.generate(batch, split="val")) for t, task in
               ((1.0, full), (0.5, half), (0.0, zero))}  # fmt: skip
    assert torch.allclose(sources[0.5], 0.5 * sources[1.0], atol=1e-5)
    assert torch.allclose(sources[0.0], torch.zeros(4, 10), atol=1e-5)  # the source's mean
    # training draws the trained source whatever the temperature
    keys = full.item_random(batch, "train", "loss"), zero.item_random(batch, "train", "loss")
    assert torch.allclose(full.noise(4, keys[0]), zero.noise(4, keys[1]))
    assert zero.noise(4, keys[1]).std() > 0.5
    with pytest.raises(RecipeError, match="sample_temperature"):
        task_at(-1.0)
