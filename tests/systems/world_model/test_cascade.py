"""The visual-prediction paper's cascades: the recipe's chain of stages and their hashes, the
training windows of a stage (the previous stage's own rollouts, cached by its hash), and the
ResNet-34 encoder option
(torchvision's names, a weight file, a stage that pretrains it)."""

from __future__ import annotations

import pytest
import torch
from conftest import REPO, TINY_CASCADE, tiny

from zoo.checkpoint import load
from zoo.errors import RecipeError, RegistryError, UsageError
from zoo.models.resnet import ResNet34Encoder, load_resnet_weights, read_weight_file
from zoo.paths import cache_root
from zoo.recipe import load_recipe
from zoo.runs import fit
from zoo.systems.world_model import WorldModelTask

CASCADE = REPO / "recipes/world_model_cascade.yaml"


def load_and_compose(path, overrides):
    from zoo.runs import compose

    return compose(load_recipe(path, overrides))


def chain(recipe):
    """The stages of a cascade, first to last."""
    stages = [recipe]
    while "previous" in stages[0].requires:
        stages.insert(0, stages[0].requires["previous"])
    return stages


def test_a_cascade_recipe_is_a_chain_of_stages_shared_between_lengths():
    three = chain(load_recipe(CASCADE))
    five = chain(load_recipe(CASCADE, ["cascade.stages=5"]))
    assert [r.name for r in three] == [f"world_model_cascade_stage{i}" for i in (1, 2, 3)]
    assert [r.cfg["task"]["cascade_stage"] for r in five] == [1, 2, 3, 4, 5]
    # N is in no hash: the first three stages of a cascade of 5 are those of a cascade of 3
    assert [r.hash for r in five[:3]] == [r.hash for r in three]
    assert len({r.hash for r in five}) == 5
    assert "previous" not in three[0].requires
    # an override reaches every stage
    tuned = chain(load_recipe(CASCADE, ["trainer.max_steps=7"]))
    assert {r.cfg["trainer"]["max_steps"] for r in tuned} == {7}


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("cascade.stages=0", "cascade.stages must be an integer from 1"),
        ("cascade.stages=two", "cascade.stages must be an integer from 1"),
        ("cascade.stage=2", "takes one key, stages: N"),
        ("requires.previous.seed=1", "every stage gets the same overrides"),
    ],
)
def test_a_bad_cascade_is_refused_in_one_line(override, message):
    with pytest.raises(RecipeError, match=message):
        load_recipe(CASCADE, [override])


def test_a_later_stage_without_its_previous_stage_is_refused():
    with pytest.raises(RecipeError, match="requires: {previous"):
        fit(load_recipe(REPO / "recipes/world_model_diff.yaml", ["task.cascade_stage=2"]))


@pytest.fixture(scope="module")
def cascade(tmp_path_factory):
    """A tiny cascade of 3 fitted in its own ZOO_HOME: the stages and their datamodules."""
    home = tmp_path_factory.mktemp("cascade-home")
    with pytest.MonkeyPatch.context() as env:
        env.setenv("ZOO_HOME", str(home))
        env.setenv("ZOO_CACHE", str(home / "cache"))
        overrides = [*tiny(CASCADE, pictures=False), "cascade.stages=3"]
        recipe = load_recipe(CASCADE, overrides)
        result = fit(recipe)
        yield home, recipe, result


def stage_data(recipe, home, monkeypatch):
    """The datamodule of a fitted stage, its predicted windows read back from the cache."""
    from zoo.runs import compose

    monkeypatch.setenv("ZOO_HOME", str(home))
    monkeypatch.setenv("ZOO_CACHE", str(home / "cache"))
    comp = compose(recipe)
    previous = recipe.requires["previous"]
    comp.task.use_requirements({"previous": find_best(previous)})
    comp.task._lent_datamodule = comp.datamodule
    comp.datamodule.setup()
    return comp


def find_best(recipe):
    from zoo.run_folder import find_finished_run

    return find_finished_run(recipe.hash).best_checkpoint


@pytest.mark.parametrize("stage", [2, 3])
def test_a_stage_trains_on_the_previous_stages_own_rollouts(cascade, stage, monkeypatch):
    home, last, _ = cascade
    recipe = chain(last)[stage - 1]
    comp = stage_data(recipe, home, monkeypatch)
    m = min(stage - 1, recipe.cfg["data"]["context_frames"])
    task, data = comp.task, comp.datamodule
    assert task.predicted_frames == m
    task.predict_context()  # read from the cache the fit wrote
    previous = load(find_best(recipe.requires["previous"]))
    windows = data.dataset("train")
    base = data._split("train")
    k = data.context_frames
    for j in range(len(windows)):
        item = windows[j]
        episode, start = windows.windows[int(item["index"])]
        assert start >= m
        frames, actions = base.episode(int(episode))
        # by hand: m frames rolled from the true window m steps earlier, fed back one by one
        context = torch.from_numpy(frames[start - m : start - m + k]).float()[None] / 255
        acts = torch.from_numpy(actions[start - m : start + k - 1])[None]
        index = item["index"][None]
        rolled = []
        for h in range(m):
            frame = previous.predict(context[:, -k:], acts[:, h : h + k], index, "train", h + 1)
            rolled.append(frame)
            context = torch.cat([context, frame[:, None]], dim=1)
        rolled = torch.cat(rolled)
        assert torch.allclose(item["context"][-m:], rolled, atol=0.5 / 255 + 1e-6)
        truth = torch.from_numpy(frames[start : start + k - m]).float() / 255
        assert torch.equal(item["context"][: k - m], truth)  # the rest is ground truth
        assert torch.equal(item["target"], torch.from_numpy(frames[start + k]).float() / 255)
        # the difference target is taken against the predicted last frame
        target = task.target_latents({k_: v[None] for k_, v in item.items()}, "train")
        assert torch.allclose(target, 2 * (item["target"] - item["context"][-1])[None])


def test_predictions_are_cached_by_the_previous_stages_hash_and_reused(cascade, monkeypatch):
    home, last, _ = cascade
    stages = chain(last)
    entries = sorted(p.name for p in (home / "cache" / "predictions").iterdir())
    windows = dict(o.split("=") for o in TINY_CASCADE if "windows" in o)["task.cascade_windows"]
    comp = stage_data(stages[-1], home, monkeypatch)
    episodes = comp.datamodule.cache.folder.name
    # <previous hash>-<its checkpoint's digest>-m<frames>-w<windows>-<episodes>
    assert len(entries) == len(stages) - 1
    for i, entry in enumerate(sorted(entries, key=lambda e: e.split("-m")[1])):
        assert entry.startswith(f"{stages[i].hash}-")
        assert entry.endswith(f"-m{i + 1}-w{windows}-{episodes}")

    def refuse(self):
        raise AssertionError("the previous stage was loaded again: the cache was not reused")

    monkeypatch.setattr(WorldModelTask, "previous_stage", refuse)
    comp.task.predict_context()
    assert len(comp.datamodule.dataset("train")) > 0


def test_the_last_stage_reports_horizon_columns_and_action_sensitivity(cascade):
    _, _, result = cascade
    metrics = result.metrics["metrics"]
    horizon = 3  # the tiny task's
    for split in ("test", "ood_test"):
        for column in ("psnr_1", f"psnr_{horizon}", "ssim_1", "moved"):
            assert f"{split}/flow_difference/{column}" in metrics
        # the model row's `moved` is the zeroed-action row's own
        assert metrics[f"{split}/flow_difference/moved"] == pytest.approx(
            metrics[f"{split}/zero_actions/moved"]
        )


# -- the ResNet-34 encoder ------------------------------------------------------------------------

# torchvision's names of a ResNet-34's parameters and buffers, written out here independently
BN = ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")


def torchvision_resnet34_keys() -> set[str]:
    keys = {"conv1.weight", *(f"bn1.{b}" for b in BN), "fc.weight", "fc.bias"}
    for layer, blocks in enumerate((3, 4, 6, 3), start=1):
        for block in range(blocks):
            p = f"layer{layer}.{block}."
            keys |= {f"{p}conv1.weight", f"{p}conv2.weight"}
            keys |= {f"{p}bn{i}.{b}" for i in (1, 2) for b in BN}
            if layer > 1 and block == 0:
                keys |= {f"{p}downsample.0.weight", *(f"{p}downsample.1.{b}" for b in BN)}
    return keys


def test_the_resnet34_has_torchvisions_names_and_sizes():
    encoder = ResNet34Encoder(in_channels=3)
    assert set(encoder.state_dict()) == torchvision_resnet34_keys() - {"fc.weight", "fc.bias"}
    # torchvision's resnet34 has 21,797,672 parameters, 513,000 of them in its classifier
    assert sum(p.numel() for p in encoder.parameters()) == 21_797_672 - 513_000
    shapes = [f.shape[1:] for f in encoder(torch.rand(1, 3, 64, 64))]
    assert shapes == [(64, 32, 32), (64, 16, 16), (128, 8, 8), (256, 4, 4), (512, 2, 2)]


def test_a_torchvision_weight_file_loads_its_rgb_kernel_spread_over_the_frames(tmp_path):
    source = ResNet34Encoder(in_channels=3).eval()
    state = {k: v.clone() for k, v in source.state_dict().items()}
    state["fc.weight"], state["fc.bias"] = torch.zeros(1000, 512), torch.zeros(1000)
    path = tmp_path / "resnet34-b627a593.pth"
    torch.save(state, path)
    encoder = ResNet34Encoder(in_channels=18).eval()  # a noisy frame and 5 past frames
    load_resnet_weights(encoder, read_weight_file(path), str(path))
    image = torch.rand(2, 3, 32, 32)
    with torch.no_grad():  # six copies of one image give the RGB network's features
        for a, b in zip(encoder(image.repeat(1, 6, 1, 1)), source(image), strict=True):
            assert torch.allclose(a, b, atol=1e-4)


def test_an_old_weight_file_without_batch_counters_or_of_grey_frames_loads(tmp_path):
    source = ResNet34Encoder(in_channels=3).eval()
    # torchvision's ImageNet files predate BatchNorm's num_batches_tracked
    state = {k: v for k, v in source.state_dict().items() if "num_batches_tracked" not in k}
    grey = ResNet34Encoder(in_channels=4).eval()  # a grey noisy frame and 3 grey past frames
    load_resnet_weights(grey, state, "resnet34-b627a593.pth")
    image = torch.rand(2, 1, 32, 32)
    with torch.no_grad():  # four copies of a grey image: the RGB network's features of it
        for a, b in zip(
            grey(image.repeat(1, 4, 1, 1)), source(image.repeat(1, 3, 1, 1)), strict=True
        ):
            assert torch.allclose(a, b, atol=1e-4)


def test_a_missing_or_wrong_weight_file_is_one_line(tmp_path):
    with pytest.raises(UsageError, match="resnet34-b627a593.pth") as missing:
        read_weight_file(tmp_path / "nowhere.pth")
    assert "\n" not in str(missing.value)
    torch.save({"conv1.weight": torch.zeros(64, 3, 7, 7)}, tmp_path / "other.pth")
    with pytest.raises(UsageError, match="lacks the ResNet-34 parameter 'bn1.weight'"):
        load_resnet_weights(ResNet34Encoder(), read_weight_file(tmp_path / "other.pth"), "x")
    # a recipe naming a missing file stops when it is composed, before anything is fitted
    path = REPO / "recipes/world_model_cascade_pretrained.yaml"
    with pytest.raises(UsageError, match="not found") as composed:
        load_and_compose(path, [f"task.denoiser.weights={tmp_path / 'nowhere.pth'}"])
    assert "\n" not in str(composed.value)


def test_a_pretrained_cascade_starts_each_stage_from_the_frame_denoisers_encoder(zoo_home):
    path = REPO / "recipes/world_model_cascade_pretrained.yaml"
    recipe = load_recipe(path, [*tiny(path, pictures=False), "trainer.max_steps=0"])
    fit(recipe)
    encoder = load(find_best(recipe.requires["encoder"])).denoiser.encoder
    for stage in chain(recipe):
        # 0 steps: the stage's weights are its start, the pretrained encoder spread over the
        # stacked frames (the noisy target and K past frames: 3 + 3K channels)
        mine = load(find_best(stage)).denoiser.encoder
        kernel = encoder.conv1.weight
        spread = kernel[:, torch.arange(mine.in_channels) % 3] * (3 / mine.in_channels)
        assert torch.allclose(mine.conv1.weight, spread)
        assert torch.equal(mine.layer4[2].conv2.weight, encoder.layer4[2].conv2.weight)
    assert (cache_root("predictions")).is_dir()


def test_the_resnet_unet_denoises_frames_with_its_condition_and_refuses_other_sizes(tmp_path):
    from zoo.models.condition import Condition
    from zoo.models.denoisers import ResNetUNet

    net = ResNetUNet(shape=(3, 32, 32), decoder_channels=(8, 8, 8, 8, 8), cond_dim=4,
                     concat_channels=6)  # fmt: skip
    cond = Condition(pooled=torch.randn(2, 4), concat=torch.rand(2, 6, 32, 32))
    out = net(torch.randn(2, 3, 32, 32), torch.rand(2), cond)
    assert out.shape == (2, 3, 32, 32)
    assert not out.any()  # a zero-initialised output: the model starts at the objective's mean
    with pytest.raises(ValueError, match="pooled and concat"):
        net(torch.randn(2, 3, 32, 32), torch.rand(2), None)
    with pytest.raises(ValueError, match="multiples of 32"):
        ResNetUNet(shape=(3, 48, 48))
    # weights: a torchvision file on the disk starts the encoder when a fit starts, not before
    torch.save(ResNet34Encoder().state_dict(), tmp_path / "resnet34.pth")
    loaded = ResNetUNet(shape=(3, 32, 32), weights=str(tmp_path / "resnet34.pth"))
    loaded.check_weight_file()
    loaded.load_weight_file()
    assert torch.equal(
        loaded.encoder.layer1[0].conv1.weight,
        torch.load(tmp_path / "resnet34.pth")["layer1.0.conv1.weight"],
    )


def test_a_cascade_whose_stage_index_is_linked_nowhere_is_refused(tmp_path):
    recipe = tmp_path / "unlinked.yaml"
    recipe.write_text(f"base: [{REPO / 'recipes/world_model_diff.yaml'}]\ncascade: {{stages: 2}}\n")
    with pytest.raises(RecipeError, match="cascade.stage is linked nowhere"):
        load_recipe(recipe)


def test_a_stage_may_start_from_the_previous_stages_weights(zoo_home):
    overrides = [*tiny(CASCADE, pictures=False), "task.cascade_init=previous"]
    recipe = load_recipe(CASCADE, [*overrides, "trainer.max_steps=0"])
    fit(recipe)
    first, second = (load(find_best(r)) for r in chain(recipe))
    # 0 steps: stage 2's network is stage 1's, its target's statistics its own windows'
    for name, weight in [
        *first.denoiser.state_dict().items(),
        *first.conditioner.state_dict().items(),
    ]:
        mine = {**second.denoiser.state_dict(), **second.conditioner.state_dict()}
        assert torch.equal(mine[name], weight), name
    assert not torch.equal(second.latent_std, first.latent_std)


def test_a_stage_trains_the_same_whether_its_predictions_were_cached_or_not(zoo_home):
    recipe = load_recipe(CASCADE, tiny(CASCADE, pictures=False))
    first = fit(recipe).metrics["metrics"]
    again = fit(recipe, fresh=True).metrics["metrics"]  # the predictions come from the cache now
    assert first == again


def test_rollout_shares_are_a_rollouts_own_contexts():
    from zoo.systems.world_model.video_episodes import predicted_counts, rollout_context_shares

    # by hand: a 10-step rollout's contexts hold 0, 1, 2, 2, ... of its own frames (m = 2)
    assert rollout_context_shares(2, 10).tolist() == [0.1, 0.1, 0.8]
    assert rollout_context_shares(3, 2).tolist() == [0.5, 0.5, 0.0, 0.0]
    counts = predicted_counts(rollout_context_shares(2, 10), 37)
    assert sorted(counts.tolist()) == [0] * 4 + [1] * 4 + [2] * 29
    assert counts[:10].tolist() != sorted(counts[:10].tolist())  # spread, not in a block


def test_rollout_contexts_mix_true_and_predicted_frames_as_a_rollout_does(cascade, monkeypatch):
    home, last, _ = cascade
    recipe = chain(last)[2]  # stage 3: m = 2 predicted frames
    comp = stage_data(recipe, home, monkeypatch)
    task, data = comp.task, comp.datamodule
    task.cascade_contexts = "rollout"
    task.predict_context()  # the same cache entry: how predictions are read, not what they are
    windows, base = data.dataset("train"), data._split("train")
    m, k, horizon = task.predicted_frames, data.context_frames, task.horizon
    picks, predicted = data.predicted["train"]
    true_frames = 0
    for j in range(len(windows)):
        item = windows[j]
        assert int(item["index"]) == picks[j]
        episode, start = windows.windows[picks[j]]
        frames, actions = base.episode(int(episode))
        as_float = lambda a: torch.from_numpy(a).float() / 255  # noqa: E731
        # the context that ends where the shown predictions end: true frames, then predicted
        shown = next(s for s in range(m + 1) if torch.equal(
            item["target"], as_float(frames[start - m + s + k])
        ))  # fmt: skip
        begin = start - m + shown
        assert torch.equal(
            item["context"][: k - shown], as_float(frames[begin : begin + k - shown])
        )
        assert torch.equal(item["context"][k - shown :], as_float(predicted[j, :shown]))
        assert torch.equal(item["actions"], torch.from_numpy(actions[begin : begin + k]))
        true_frames += k - shown
    # the share of true frames in the contexts is a rollout's: step h reads min(h - 1, m) of
    # its own predictions (counted by hand, step by step)
    rollout = [k - min(h - 1, m) for h in range(1, horizon + 1)]
    expected = sum(rollout) / (k * horizon)
    assert abs(true_frames / (k * len(windows)) - expected) <= 1 / len(windows)
    # the default stays: every window shows all m predicted frames
    task.cascade_contexts = "predicted"
    task.predict_context()
    assert all(torch.equal(data.dataset("train")[j]["context"][-m:], as_float(predicted[j]))
               for j in range(len(windows)))  # fmt: skip


def test_cascade_contexts_is_a_recipe_setting_with_a_clear_error():
    comp = load_and_compose(
        CASCADE, [*tiny(CASCADE, pictures=False), "task.cascade_contexts=rollout"]
    )
    assert comp.task.cascade_contexts == "rollout"
    with pytest.raises(
        RegistryError, match="cascade_contexts: 'all' is not allowed .* 'predicted', 'rollout'"
    ):
        load_and_compose(CASCADE, [*tiny(CASCADE, pictures=False), "task.cascade_contexts=all"])
