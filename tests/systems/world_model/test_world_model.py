"""The visual-prediction paper's world model: targets and their inverse, the rollout metrics,
guidance over actions,
tiny fits of both recipes, and `zoo sample`."""

from __future__ import annotations

import csv
import json

import pytest
import torch
from conftest import REPO, TINY_ROBOT_VIDEO, TINY_TRAIN, run_zoo, task_tiny
from lerobot_files import ACTION, CAMERA, write_lerobot_dataset
from torchmetrics.functional.image import (
    peak_signal_noise_ratio,
    structural_similarity_index_measure,
)

from zoo.models.condition import Condition
from zoo.models.conditioners import ActionConditioner
from zoo.models.denoisers.unet import UNet
from zoo.models.guidance import GuidedDenoiser
from zoo.models.objectives import FlowMatching
from zoo.recipe import load_recipe
from zoo.registry import Factory
from zoo.runs import fit
from zoo.systems.world_model import RolloutMetrics, WorldModelTask

TINY = [*TINY_ROBOT_VIDEO, *TINY_TRAIN, *task_tiny("world_model")]


def make_task(target: str = "difference", **kwargs) -> WorldModelTask:
    denoiser = Factory(
        UNet, channels=8, channel_mult=(1, 2), attention_levels=(), embedding="multiplicative"
    )
    conditioner = Factory(ActionConditioner, dim=16, hidden=16)
    task = WorldModelTask(
        denoiser, FlowMatching(), conditioner, target=target, frame_size=16, context_frames=3,
        action_dim=4, sample_steps=2, **kwargs,
    )  # fmt: skip
    with torch.no_grad():  # not the zero start of the output layers: make the actions matter
        for weight in task.denoiser.parameters():
            if weight.dim() > 1 and not weight.any():
                weight.normal_(0.0, 0.2, generator=torch.Generator().manual_seed(weight.numel()))
    return task.eval()


def frames(*shape) -> torch.Tensor:
    return torch.rand(*shape, generator=torch.Generator().manual_seed(sum(shape)))


@pytest.mark.parametrize("target", ["frame", "difference"])
def test_the_target_inverts_to_the_next_frame(target):
    task = make_task(target)
    last, nxt = frames(4, 3, 16, 16), frames(4, 3, 16, 17)[..., :16]
    x = task.target_of(nxt, last)
    if target == "difference":
        torch.testing.assert_close(x, 2 * (nxt - last))
    torch.testing.assert_close(task.frame_of(x, last), nxt)


def test_sampling_turns_the_generated_difference_into_the_frame(monkeypatch):
    """At sampling the task standardises back and adds the last frame, exactly inverting what
    training regresses: a sampler that returns the standardised target gives the true frame."""
    task = make_task("difference")
    task.latent_mean.fill_(0.01)
    task.latent_std.fill_(0.2)
    context, nxt = frames(2, 3, 3, 16, 16), frames(2, 3, 16, 18)[..., :16]
    wanted = task.normalize(task.target_of(nxt, context[:, -1]))
    monkeypatch.setattr(task.objective, "sample", lambda *a, **k: wanted)
    predicted = task.predict(context, torch.zeros(2, 3, 4), torch.arange(2), "val")
    torch.testing.assert_close(predicted, nxt)


def test_rollout_feeds_its_predictions_back(monkeypatch):
    task = make_task("frame")
    seen = []

    def fake_predict(context, actions, index, split, draw, guidance, steps):
        seen.append((context.clone(), actions.clone(), draw))
        return torch.full_like(context[:, -1], draw / 10)

    monkeypatch.setattr(task, "predict", fake_predict)
    context, actions = frames(1, 3, 3, 16, 16), torch.arange(5.0).view(1, 5, 1).expand(1, 5, 4)
    out = task.rollout(context, actions, torch.zeros(1, dtype=torch.long), "val", horizon=3)
    assert out.shape == (1, 3, 3, 16, 16)
    assert [d for _, _, d in seen] == [1, 2, 3]
    torch.testing.assert_close(seen[2][0][:, 1:], out[:, :2])  # the two predictions fed back
    torch.testing.assert_close(seen[2][0][:, 0], context[:, 2])  # after the newest past frame
    torch.testing.assert_close(seen[2][1][0, :, 0], torch.tensor([2.0, 3.0, 4.0]))


def test_rollout_metrics_equal_torchmetrics_functional_forms():
    preds, future = frames(3, 2, 3, 32, 32), frames(3, 2, 3, 32, 33)[..., :32]
    row = RolloutMetrics(horizon=2, moved=True)
    row.update(preds[:2], future[:2], reference=future[:2])
    row.update(preds[2:], future[2:], reference=future[2:])
    values = row.compute()
    for h in range(2):
        per_image = [
            peak_signal_noise_ratio(preds[i, h], future[i, h], data_range=1.0) for i in range(3)
        ]
        psnr = torch.stack(per_image).mean()
        ssim = structural_similarity_index_measure(preds[:, h], future[:, h], data_range=1.0)
        torch.testing.assert_close(torch.tensor(row.per_step()["psnr"][h]), psnr)
        torch.testing.assert_close(torch.tensor(row.per_step()["ssim"][h]), ssim)
    torch.testing.assert_close(values["psnr_2"], torch.tensor(row.per_step()["psnr"][1]))
    torch.testing.assert_close(values["moved"], (preds - future).abs().mean())


def test_an_exact_copy_has_a_finite_psnr():
    future = frames(2, 1, 3, 16, 16)
    row = RolloutMetrics(horizon=1)
    row.update(future.clone(), future)
    assert row.compute()["psnr"] == pytest.approx(100.0)


def test_guidance_over_actions_keeps_the_frames_and_is_conditional_at_scale_1():
    task = make_task("difference", p_uncond=0.1)
    torch.nn.init.normal_(task.null.pooled, std=1.0)
    batch = {"context": frames(2, 3, 3, 16, 16), "actions": torch.randn(2, 3, 4)}
    cond = task.condition(batch)
    null = task.null.null_like(cond)
    assert torch.equal(null.concat, cond.concat)  # the past frames stay
    assert not torch.allclose(null.pooled, cond.pooled)  # the actions go
    x, t = torch.randn(2, 3, 16, 16), torch.full((2,), 0.3)
    conditional = task.denoiser(x, t, cond)
    unconditional = task.denoiser(x, t, Condition(pooled=null.pooled, concat=cond.concat))
    assert not torch.allclose(conditional, unconditional, atol=1e-4)
    torch.testing.assert_close(
        GuidedDenoiser(task.denoiser, task.null, 1.0)(x, t, cond), conditional
    )
    guided = GuidedDenoiser(task.denoiser, task.null, 2.5)(x, t, cond)
    expected = unconditional + 2.5 * (conditional - unconditional)
    torch.testing.assert_close(guided, expected, atol=1e-4, rtol=1e-4)  # batched: float order
    # the task's own sampling at scale 1 is the conditional model's
    index = torch.arange(2)
    at_one = task.predict(batch["context"], batch["actions"], index, "val", guidance=1.0)
    task.guidance_scale = 1.0
    plain = task.predict(batch["context"], batch["actions"], index, "val")
    torch.testing.assert_close(at_one, plain)


def test_actions_are_standardised_with_the_training_statistics():
    task = make_task()
    task.action_mean.copy_(torch.tensor([1.0, 2.0, 3.0, 4.0]))
    task.action_std.copy_(torch.tensor([2.0, 2.0, 2.0, 2.0]))
    seen = {}
    original = task.conditioner.forward
    task.conditioner.forward = lambda b: (seen.update(b), original(b))[1]
    task.condition(
        {"context": frames(1, 3, 3, 16, 16), "actions": torch.tensor([[[1.0, 2, 3, 4]] * 3])}
    )
    assert torch.equal(seen["actions"], torch.zeros(1, 3, 4))


@pytest.fixture(scope="module")
def fitted(module_home):
    """The tiny difference model with its pictures, fitted once for this module."""
    with pytest.MonkeyPatch.context() as env:
        env.setenv("ZOO_HOME", str(module_home))
        env.delenv("ZOO_CACHE", raising=False)
        # wandb (offline) too: the strips go there as images, the GIFs as videos
        result = fit(load_recipe(REPO / "recipes/world_model_diff.yaml", [*TINY, "logger=wandb"]))
    return module_home, result


def test_tiny_fit_prints_the_rollout_table_with_its_baseline(fitted):
    from zoo.systems.world_model.robot_video import RobotVideoDataModule

    _, result = fitted
    metrics = result.metrics["metrics"]
    # the rows made from the model's own rollouts, which zoo compare keeps with the model
    assert result.metrics["variant_rows"] == ["zero_actions", "shuffled_actions"]
    for split in ("test", "ood_test"):
        for row in ("flow_difference", "zero_actions", "shuffled_actions", "copy_last"):
            assert f"{split}/{row}/psnr" in metrics and f"{split}/{row}/ssim_3" in metrics
        assert f"{split}/zero_actions/moved" in metrics
        # paired over the same rollouts: the mean difference is the rows' PSNR difference
        for row in ("zero_actions", "shuffled_actions", "copy_last"):
            key = f"{split}_difference/model_vs_{row}/psnr"
            diff = metrics[f"{split}/flow_difference/psnr"] - metrics[f"{split}/{row}/psnr"]
            assert metrics[key] == pytest.approx(diff, abs=1e-4)
            assert metrics[f"{key}_low"] <= metrics[key] <= metrics[f"{key}_high"]
    # copy_last, computed here independently from the data
    recipe = load_recipe("recipes/world_model_diff.yaml", TINY)
    data = RobotVideoDataModule(**{k: v for k, v in recipe.cfg["data"].items() if k != "name"})
    data.horizon = 3
    data.setup()
    rollouts = data.rollouts("test")
    values = []
    for i in range(min(2, len(rollouts))):
        item = rollouts[i]
        for h in range(3):
            values.append(
                peak_signal_noise_ratio(item["context"][-1], item["future"][h], data_range=1.0)
            )
    assert metrics["test/copy_last/psnr"] == pytest.approx(
        float(torch.stack(values).mean()), rel=1e-5
    )
    pictures = result.run.path / "pictures"
    with open(pictures / "rollout_steps.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["row"] for r in rows} == {
        "flow_difference",
        "zero_actions",
        "shuffled_actions",
        "copy_last",
    }
    assert (pictures / "rollout_steps.png").is_file()
    assert len(list(pictures.glob("rollout_test_*.gif"))) == 2  # eval_rollouts: 2
    media = list((result.run.path / "wandb").rglob("*.gif"))
    assert media, "the GIFs did not reach wandb"


@pytest.mark.slow  # issue 37: the fast suite's budget; its command has fast tests
def test_zoo_sample_rolls_out_a_val_episode_and_a_lerobot_one(fitted, tmp_path):
    home, result = fitted
    ckpt = result.run.best_checkpoint
    out = tmp_path / "samples"
    done = run_zoo(
        home, "sample", str(ckpt), "--val-index", "0", "--horizon", "3", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    assert "PSNR per step (dB):" in done.stdout
    assert sorted(p.suffix for p in out.iterdir()) == [".gif", ".png"]
    from PIL import Image

    gif = Image.open(next(out.glob("*.gif")))
    assert gif.n_frames == 3
    zero = run_zoo(
        home,
        "sample",
        str(ckpt),
        "--val-index",
        "0",
        "--horizon",
        "3",
        "--zero-actions",
        "--out",
        str(out),
    )
    assert zero.returncode == 0 and len(list(out.glob("*zero_actions*"))) == 2, zero.stderr
    root = write_lerobot_dataset(tmp_path / "ds", "v3.0", [12, 14])
    lerobot = run_zoo(
        home, "sample", str(ckpt), "--lerobot", str(root), "--episode", "1", "--start", "2",
        "--horizon", "4", "--camera", CAMERA, "--action", ACTION, "--out", str(tmp_path / "lr"),
    )  # fmt: skip
    assert lerobot.returncode == 0, lerobot.stderr
    assert len(list((tmp_path / "lr").glob("episode1_step2.*"))) == 2


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--val-index", "0", "--horizon", "0"], "--horizon must be at least 1"),
        (["--val-index", "999"], "out of range"),
        (["--prompt", "a box"], "unrecognized arguments: --prompt"),
    ],
)
def test_zoo_sample_refuses_bad_input_in_one_line(fitted, tmp_path, args, expected):
    home, result = fitted
    out = tmp_path / "nothing"
    done = run_zoo(home, "sample", str(result.run.best_checkpoint), *args, "--out", str(out))
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("zoo: error")]
    assert len(errors) == 1 and expected in errors[0], done.stderr
    assert not out.exists()


def test_task_refuses_data_of_another_size(zoo_home):
    from zoo.errors import RecipeError
    from zoo.runs import compose

    recipe = load_recipe("recipes/world_model_diff.yaml", [*TINY, "task.action_dim=7"])
    with pytest.raises(RecipeError, match="task.action_dim is 7 but the data has 4"):
        compose(recipe)


def test_frame_recipe_differs_only_in_its_target():
    diff = load_recipe("recipes/world_model_diff.yaml").cfg
    frame = load_recipe("recipes/world_model_fm.yaml").cfg
    assert frame["task"].pop("target") == "frame" and diff["task"].pop("target") == "difference"
    assert json.dumps(frame["task"], sort_keys=True) == json.dumps(diff["task"], sort_keys=True)
    assert frame["data"] == diff["data"]


def test_zoo_eval_rolls_out_another_horizon_without_training(fitted, tmp_path):
    home, result = fitted
    out = tmp_path / "eval.json"
    done = run_zoo(
        home, "eval", str(result.run.best_checkpoint), "task.horizon=2", "task.pictures=false",
        "--json", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    metrics = json.loads(out.read_text())["metrics"]
    assert "test/flow_difference/psnr_2" in metrics and "test/flow_difference/psnr_3" not in metrics
    # the first step is the same rollout step as in the fit's evaluation (same noise keys)
    first = result.metrics["metrics"]["test/flow_difference/psnr_1"]
    assert metrics["test/flow_difference/psnr_1"] == pytest.approx(first, rel=1e-5)


def test_a_rollout_does_not_depend_on_its_batch(fitted):
    """Each item's noise comes from its own key: alone or batched, the same rollouts (so the
    table does not depend on the batch size or on the number of processes)."""
    from zoo.checkpoint import load
    from zoo.systems.world_model.robot_video import RobotVideoDataModule

    _, result = fitted
    task = load(result.run.best_checkpoint).eval()
    recipe = load_recipe(REPO / "recipes/world_model_diff.yaml", TINY)
    data = RobotVideoDataModule(**{k: v for k, v in recipe.cfg["data"].items() if k != "name"})
    data.horizon = task.horizon
    data.setup()
    items = [data.rollouts("val")[i] for i in range(2)]
    batch = {k: torch.stack([it[k] for it in items]) for k in items[0]}
    together = task.item_rollouts(batch, "val")
    for i, item in enumerate(items):
        alone = task.item_rollouts({k: v[None] for k, v in item.items()}, "val")
        for row in together:
            torch.testing.assert_close(alone[row][0], together[row][i], atol=1e-5, rtol=1e-5)
