"""The Vision2Touch paper's GAN: the gradient penalty against a hand computation, the PatchGAN's
receptive field against the gradient of one score, DAC's pair loss, the critic/generator schedule
and both optimisers in the checkpoint, exact resume, a non-finite loss, and the recipe's Table 1
with `zoo eval` and `zoo sample` at tiny size."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
import torch
from conftest import REPO, ZOO, Crash, crash_at, kill_after_first_checkpoint, tiny, zoo_in_process
from torch import nn

from zoo.errors import RecipeError, ZooError
from zoo.models.gan import Discriminator, PatchCritic, UNetGenerator, receptive_field
from zoo.recipe import load_recipe
from zoo.runs import RunFolder, compose, fit
from zoo.systems.vision_to_touch.clusters import dac_loss, dac_thresholds
from zoo.systems.vision_to_touch.gan import GASFGANTask
from zoo.systems.vision_to_touch.gan_losses import feature_matching_loss, gradient_penalty
from zoo.systems.vision_to_touch.materials import PROPERTY_NAMES

RECIPE = "recipes/vision_to_touch.yaml"


class QuadraticCritic(Discriminator):
    """Scores ``w x²`` at every pixel: the gradient of a pair's mean score is ``2 w x / N``."""

    def __init__(self, side: int) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.linspace(0.5, 3.0, side * side).reshape(1, 1, side, side))

    def features(self, condition, images):
        return [self.w * images**2]


def test_the_gradient_penalty_is_the_hand_computed_one():
    g = torch.Generator().manual_seed(0)
    real, fake = torch.rand(3, 1, 4, 4, generator=g), torch.rand(3, 1, 4, 4, generator=g)
    eps = torch.tensor([0.0, 0.3, 1.0])
    critic = QuadraticCritic(4)
    got = gradient_penalty(critic, torch.zeros(3, 3, 4, 4), real, fake, eps)
    w = critic.w.detach().numpy()[0, 0]
    expected = []
    for i in range(3):
        mixed = eps[i].item() * real[i, 0].numpy() + (1 - eps[i].item()) * fake[i, 0].numpy()
        grad = 2 * w * mixed / 16  # d/dx of mean(w x²)
        expected.append((np.sqrt((grad**2).sum()) - 1) ** 2)
    assert got.item() == pytest.approx(np.mean(expected), rel=1e-5)
    got.backward()  # the penalty trains the critic: it has a gradient
    assert critic.w.grad is not None and critic.w.grad.abs().sum() > 0


def test_the_patch_critics_penalty_is_per_item_no_batch_statistics():
    torch.manual_seed(0)
    critic = PatchCritic(channels=4, layers=2, norm="instance")
    images = torch.rand(4, 3, 16, 16)
    real, fake = torch.rand(4, 1, 20, 20) * 2 - 1, torch.rand(4, 1, 20, 20) * 2 - 1
    eps = torch.rand(4)
    batch = gradient_penalty(critic, images, real, fake, eps)
    alone = [gradient_penalty(critic, images[i : i + 1], real[i : i + 1], fake[i : i + 1],
                              eps[i : i + 1]) for i in range(4)]  # fmt: skip
    assert batch.item() == pytest.approx(torch.stack(alone).mean().item(), rel=1e-5)


@pytest.mark.parametrize("layers, side", [(3, 70), (2, 34), (1, 16)])
def test_a_patch_scores_receptive_field_is_what_the_gradient_reaches(layers, side):
    critic = PatchCritic(channels=2, layers=layers, norm="none")
    assert critic.receptive_field == side == receptive_field(critic.blocks)
    images = torch.rand(1, 1, 128, 128, requires_grad=True)
    scores = critic.features(torch.rand(1, 3, 128, 128), images)[-1]
    h, w = scores.shape[-2:]
    scores[0, 0, h // 2, w // 2].backward()  # one patch's score
    rows, cols = torch.nonzero(images.grad[0, 0], as_tuple=True)
    assert int(rows.max() - rows.min()) + 1 == side and int(cols.max() - cols.min()) + 1 == side


def test_the_critic_refuses_batch_norm_and_the_generator_sizes_any_code():
    with pytest.raises(ValueError, match="never batch"):
        PatchCritic(norm="batch")
    net = UNetGenerator(channels=(4, 8, 8))
    assert net.working_size(75) == 80 and net.bottleneck_size(75) == 10
    assert net(torch.rand(2, 3, 64, 64), size=75).shape == (2, 1, 75, 75)
    with pytest.raises(ValueError, match="must match the bottleneck"):
        net(torch.rand(2, 3, 64, 64), size=75, fusion=torch.zeros(2, 8, 5, 5))


def test_feature_matching_is_the_mean_l1_over_layers_before_the_scores():
    real = [torch.zeros(2, 3), torch.zeros(2, 5), torch.zeros(2, 1)]
    fake = [torch.ones(2, 3), torch.full((2, 5), 2.0), torch.full((2, 1), 100.0)]
    assert feature_matching_loss(real, fake).item() == pytest.approx(1.0 + 2.0)


def test_dac_labels_confident_pairs_and_leaves_the_ambiguous_out():
    assert dac_thresholds(0.0) == pytest.approx((0.95, 0.455))
    assert dac_thresholds(1.0) == pytest.approx((0.5, 0.5))
    same = torch.tensor([[9.0, 0.0], [9.0, 0.0]])
    different = torch.tensor([[9.0, 0.0], [0.0, 9.0]])
    assert dac_loss(same, 0.95, 0.455).item() < 1e-3  # cosine 1, labelled "same"
    assert dac_loss(different, 0.95, 0.455).item() < 1e-3  # cosine 0, labelled "different"
    # a pair too similar to call "different" and too far to call "same": no loss at all
    ambiguous = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    assert dac_loss(ambiguous, 0.95, 0.1).item() == 0
    assert dac_loss(ambiguous, 0.5, 0.455).item() > 0.1  # once chosen, it is pulled together


def tiny_gan(*extra: str) -> list[str]:
    return [*tiny(RECIPE, pictures=False), *extra]


def test_the_critic_updates_every_batch_and_the_generator_every_n_critic_th(zoo_home):
    recipe = load_recipe(RECIPE, tiny_gan("trainer.max_steps=7", "task.n_critic=3",
                                          "trainer.check_val_every_n_epoch=100"))  # fmt: skip
    result = fit(recipe)  # no validation: the best checkpoint is the last
    checkpoint = torch.load(result.run.best_checkpoint, weights_only=False)
    assert checkpoint["global_step"] == 7 and result.metrics["steps"] == 7
    critic, generator = checkpoint["optimizer_states"]  # both optimisers are saved
    assert {int(s["step"]) for s in critic["state"].values()} == {7}
    assert {int(s["step"]) for s in generator["state"].values()} == {2}  # batches 3 and 6
    task = compose(recipe).task
    assert [task.generator_updates_at(s) for s in range(7)] == [
        False, False, True, False, False, True, False,
    ]  # fmt: skip


def test_a_cosine_schedule_decays_both_named_optimisers_to_zero(zoo_home):
    """Under manual optimisation the GAN steps its schedules itself, one step a batch."""
    recipe = load_recipe(RECIPE, tiny_gan(
        "trainer.max_steps=6", "task.lr_schedule=cosine", "task.warmup_steps=2",
        "task.lr_critic=0.002", "trainer.check_val_every_n_epoch=100",
    ))  # fmt: skip
    checkpoint = torch.load(fit(recipe).run.best_checkpoint, weights_only=False)
    assert len(checkpoint["lr_schedulers"]) == 2
    bases = (0.002, recipe.cfg["task"]["lr_generator"])  # critic, then generator
    for state, base in zip(checkpoint["lr_schedulers"], bases, strict=True):
        assert state["base_lrs"] == [pytest.approx(base)] and state["last_epoch"] == 6
    for optimizer in checkpoint["optimizer_states"]:
        assert optimizer["param_groups"][0]["lr"] == pytest.approx(0.0, abs=1e-12)


# 7 training materials in batches of 2: 3 steps an epoch; a checkpoint every 2 steps
RESUMABLE = (
    "data.batch_size=2",
    "trainer.max_steps=8",
    "checkpoint_every=2",
    "trainer.check_val_every_n_epoch=100",
)


def test_a_crashed_gan_resumes_to_the_uninterrupted_weights_and_metrics(
    zoo_home, tmp_path, monkeypatch
):
    recipe = load_recipe(RECIPE, tiny_gan(*RESUMABLE))
    straight = fit(recipe)
    monkeypatch.setenv("ZOO_HOME", str(tmp_path / "second-home"))
    with monkeypatch.context() as m:
        crash_at(m, 5)  # mid-epoch (epoch 1, batch 2), after the checkpoint of step 4
        with pytest.raises(Crash):
            fit(recipe)
    resumed = fit(recipe)
    assert resumed.metrics["resumed_from_step"] == 4 and resumed.metrics["steps"] == 8
    assert resumed.metrics["metrics"] == straight.metrics["metrics"]
    a = torch.load(straight.run.best_checkpoint, weights_only=False)  # no validation: the last
    b = torch.load(resumed.run.best_checkpoint, weights_only=False)
    for key, value in a["state_dict"].items():
        assert torch.equal(value, b["state_dict"][key]), key
    for opt_a, opt_b in zip(a["optimizer_states"], b["optimizer_states"], strict=True):
        for i, state in opt_a["state"].items():
            assert all(torch.equal(v, opt_b["state"][i][k]) for k, v in state.items())


@pytest.mark.slow
def test_a_sigkilled_gan_resumes_to_the_uninterrupted_metrics(zoo_home, tmp_path, monkeypatch):
    overrides = tiny_gan(*RESUMABLE, "trainer.max_steps=30", "data.n_materials=24")
    fit(load_recipe(RECIPE, overrides).requires["regression"])  # the stages both homes share
    fit(load_recipe(RECIPE, overrides).requires["clusters"])
    straight_home = tmp_path / "straight"
    (straight_home / "runs").mkdir(parents=True)
    for stage in ("gasf_features", "vt_clusters", "tactile_regression"):
        os.symlink(zoo_home / "runs" / stage, straight_home / "runs" / stage)
    command = [ZOO, "fit", RECIPE, *overrides]
    env = {**os.environ, "ZOO_HOME": str(zoo_home)}
    run = kill_after_first_checkpoint(command, env, zoo_home / "runs" / "vision_to_touch")
    killed_at = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"]
    assert 2 <= killed_at < 30
    resumed = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    monkeypatch.setenv("ZOO_HOME", str(straight_home))
    straight = fit(load_recipe(RECIPE, overrides))
    a = json.loads((run / "metrics.json").read_text())
    assert a["resumed_from_step"] == killed_at and a["metrics"] == straight.metrics["metrics"]


def test_a_non_finite_critic_loss_stops_naming_the_last_good_checkpoint(zoo_home, monkeypatch):
    recipe = load_recipe(RECIPE, tiny_gan(*RESUMABLE))
    original = GASFGANTask.critic_loss

    def nan_after_five(self, *args):
        loss = original(self, *args)
        return loss * float("nan") if self.global_step >= 5 else loss

    monkeypatch.setattr(GASFGANTask, "critic_loss", nan_after_five)
    with pytest.raises(ZooError) as err:
        fit(recipe)
    run = RunFolder.of(recipe)
    assert "training loss is nan at step 5" in str(err.value)
    assert "cannot leave a batch out" in str(err.value)  # skipping is no way out here
    assert str(run.last_checkpoint) in str(err.value)
    assert torch.load(run.last_checkpoint, weights_only=True)["global_step"] == 4


def test_cluster_fusion_and_the_cnn_row_name_the_stages_they_need():
    base = load_recipe(RECIPE, tiny_gan())
    task = compose(base).task
    with pytest.raises(RecipeError, match="requires: {clusters: vt_clusters.yaml}"):
        task.check_requirements({"features", "regression"})
    with pytest.raises(RecipeError, match="regression: tactile_regression.yaml"):
        task.check_requirements({"features", "clusters"})
    with pytest.raises(RecipeError, match="every generator term is off"):
        compose(load_recipe(RECIPE, tiny_gan("task.adversarial=false", "task.alpha=0",
                                             "task.beta=0")))  # fmt: skip


def test_the_gan_recipe_prints_table_1_and_samples_one_image(zoo_home, tmp_path, capsys):
    from zoo.checkpoint import load
    from zoo.registry import DATAMODULES

    result = fit(load_recipe(RECIPE, tiny(RECIPE, pictures=True)))
    metrics = result.metrics["metrics"]
    for split in ("test", "ood_test"):
        for row in ("gan", "cnn", "train_mean"):
            assert np.isfinite(metrics[f"{split}/{row}/mean_mae"]), (split, row)
    assert (result.run.path / "pictures" / "property_estimates.png").is_file()
    # the cnn row is the required regression stage's CNN, the clusters the cluster stage's
    (regression,) = (zoo_home / "runs" / "tactile_regression").glob("*/metrics.json")
    own = json.loads(regression.read_text())["metrics"]
    for split in ("test", "ood_test"):
        assert metrics[f"{split}/cnn/mean_mae"] == pytest.approx(own[f"{split}/cnn/mean_mae"])
    gan = torch.load(result.run.best_checkpoint, weights_only=False)["state_dict"]
    (clusters,) = (zoo_home / "runs" / "vt_clusters").glob("*/checkpoints/best.ckpt")
    stage = torch.load(clusters, weights_only=False)["state_dict"]
    weights = {k: v for k, v in stage.items() if k.startswith("model.")}
    assert weights and all(torch.equal(gan["clusters." + k[6:]], v) for k, v in weights.items())
    checkpoint = str(result.run.best_checkpoint)
    out = zoo_in_process("eval", checkpoint, "task.perturbation=salt", "--json",
                         str(tmp_path / "salt.json"))  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    salted = json.loads((tmp_path / "salt.json").read_text())["metrics"]
    assert salted["test/gan/mean_mae"] != metrics["test/gan/mean_mae"]
    assert salted["test/train_mean/mean_mae"] == pytest.approx(metrics["test/train_mean/mean_mae"])
    out = zoo_in_process("sample", checkpoint, "--val-index", "0", "--out", str(tmp_path / "s"))
    assert out.returncode == 0, out.stderr[-2000:]
    assert "property" in out.stdout and "fRS" in out.stdout  # the table
    record = json.loads((tmp_path / "s" / "val_0000.json").read_text())
    task = load(checkpoint)
    data = DATAMODULES.build(load_recipe(RECIPE, tiny(RECIPE)).cfg["data"], "data")
    data.setup()
    item = data.dataset("val")[0]
    with torch.no_grad():  # the properties read back from the code the GAN draws
        expected = task.code.decode(task.generate(item["image"][None]))[0]
    assert list(record["estimate"]) == list(PROPERTY_NAMES)
    np.testing.assert_allclose(list(record["estimate"].values()), expected.numpy(), atol=1e-3)
    assert (tmp_path / "s" / "val_0000.png").is_file()
    # a photograph of one's own, not square: cropped, resized, estimated, no truth beside it
    import matplotlib.pyplot as plt

    plt.imsave(tmp_path / "photo.png", np.random.default_rng(0).random((30, 40, 3)))
    out = zoo_in_process("sample", checkpoint, "--image", str(tmp_path / "photo.png"), "--out",
                         str(tmp_path / "p"))  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    record = json.loads((tmp_path / "p" / "photo.json").read_text())
    assert "true" not in record and len(record["estimate"]) == 15
    assert (tmp_path / "p" / "photo.png").is_file()


def test_ddp_without_unused_parameter_search_is_refused_naming_the_strategy():
    from types import SimpleNamespace

    from lightning.pytorch.strategies import DDPStrategy

    task = compose(load_recipe(RECIPE, tiny_gan())).task
    task._trainer = SimpleNamespace(strategy=DDPStrategy(), datamodule=None)
    with pytest.raises(RecipeError, match="trainer.strategy=ddp_find_unused_parameters_true"):
        task.setup("fit")
    task._trainer = SimpleNamespace(
        strategy=DDPStrategy(find_unused_parameters=True), datamodule=None
    )
    task.setup("fit")


@pytest.mark.slow
def test_the_gan_fits_on_two_processes_and_evaluates_as_one_process_does(zoo_home):
    """Two gloo processes fit the GAN to the end (its strategy finds the parameters a critic
    step leaves without gradients); the synchronised evaluation equals one process's
    evaluation of the same checkpoint, to the flow stage's tolerance."""
    import math

    from conftest import free_port, zoo_env

    from zoo.runs import evaluate_checkpoint

    two = [
        "trainer.devices=2", "trainer.strategy=ddp_find_unused_parameters_true",
        # a bottleneck of 16 channels: GroupNorm's 8 groups hold 2 each. At the tiny 8, each
        # group is one channel of the cluster fusion's spatially constant map, whose variance
        # is 0: it normalises rounding noise, amplified 300-fold, and the estimates then
        # depend on the batch (1e-2 in a code image) whatever the process count
        "task.generator.channels=[4,16]",
    ]  # fmt: skip
    env = {**zoo_env(zoo_home), "OMP_NUM_THREADS": "1", "MASTER_PORT": str(free_port())}
    done = subprocess.run(
        [ZOO, "fit", RECIPE, *tiny_gan(*two)], cwd=REPO, env=env, capture_output=True,
        text=True, timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    (metrics_file,) = (zoo_home / "runs" / "vision_to_touch").glob("*/metrics.json")
    fitted = json.loads(metrics_file.read_text())
    assert fitted["processes"] == 2 and fitted["steps"] == 3
    single = evaluate_checkpoint(fitted["checkpoint"], trainer_settings={"devices": 1})
    assert single["processes"] == 1 and set(single["metrics"]) == set(fitted["metrics"])
    differ = {}
    for key, value in single["metrics"].items():
        theirs = fitted["metrics"][key]
        if value is None or theirs is None:
            assert value == theirs, key
            continue
        # R² of two tiny materials is a difference of near-equal sums (about -60): the two
        # processes' sums, added in another order, agree to 1e-5 of it
        rel = 1e-5 if key.rsplit("/", 1)[-1].startswith("r2") else 1e-6
        if not math.isclose(theirs, value, rel_tol=rel, abs_tol=1e-6):
            differ[key] = (value, theirs)
    assert not differ, differ
