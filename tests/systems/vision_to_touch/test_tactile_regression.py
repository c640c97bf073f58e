"""The Vision2Touch paper's measuring stick: per-property R² and MAE against scikit-learn, FID
against a Fréchet distance computed by hand, each perturbation as documented, and the regression
recipe
at tiny size (its table, its FID stage reused, `zoo eval` under a perturbation)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from conftest import tiny, zoo_in_process
from scipy import linalg
from sklearn.metrics import mean_absolute_error, r2_score
from torch import nn

from zoo.models.item_random import ItemRandom
from zoo.systems.vision_to_touch import perturbations as pt
from zoo.systems.vision_to_touch.materials import PROPERTY_NAMES
from zoo.systems.vision_to_touch.property_rows import PropertyRowMetrics

RECIPE = "recipes/tactile_regression.yaml"


class Flatten(nn.Module):
    num_features = 16

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return images[:, 0, :4, :4].reshape(len(images), 16).double()


def test_r2_and_mae_per_property_equal_scikit_learns_over_batches():
    g = torch.Generator().manual_seed(0)
    target = torch.rand(40, 15, generator=g) * 100
    estimate = (target + 10 * torch.randn(40, 15, generator=g)).clamp(0, 100)
    row = PropertyRowMetrics(PROPERTY_NAMES)
    for part in range(0, 40, 7):  # batches of 7: the result does not depend on them
        row.update(estimate[part : part + 7], target[part : part + 7])
    out = row.compute()
    r2 = r2_score(target.numpy(), estimate.numpy(), multioutput="raw_values")
    mae = mean_absolute_error(target.numpy(), estimate.numpy(), multioutput="raw_values")
    for i, p in enumerate(PROPERTY_NAMES):
        assert out[f"r2_{p}"] == pytest.approx(r2[i], abs=1e-5)
        assert out[f"mae_{p}"] == pytest.approx(mae[i], abs=1e-4)
    assert out["mean_r2"] == pytest.approx(r2.mean(), abs=1e-5)
    assert out["mean_mae"] == pytest.approx(mae.mean(), abs=1e-4)
    assert np.isnan(out["fid"])  # no feature extractor


def test_fid_is_the_frechet_distance_of_the_extractors_features():
    g = torch.Generator().manual_seed(1)
    real = torch.rand(64, 1, 8, 8, generator=g, dtype=torch.float64)
    fake = real * 0.7 + 0.2 * torch.rand(64, 1, 8, 8, generator=g, dtype=torch.float64)
    row = PropertyRowMetrics(PROPERTY_NAMES, Flatten())
    values = torch.rand(64, 15, generator=g)
    row.update(values, values, fake, real)
    a, b = Flatten()(real).numpy(), Flatten()(fake).numpy()
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    expected = ((mu_a - mu_b) ** 2).sum() + np.trace(
        cov_a + cov_b - 2 * linalg.sqrtm(cov_a @ cov_b).real
    )
    assert row.compute()["fid"] == pytest.approx(expected, rel=1e-4)
    assert not list(row.state_dict())  # the extractor is the task's: the row holds no weights


def images(n: int = 3) -> torch.Tensor:
    return torch.rand(n, 3, 20, 20, generator=torch.Generator().manual_seed(2)) * 0.8 + 0.1


def rng(setting: str) -> ItemRandom:
    return ItemRandom.of(0, "val", setting, torch.arange(3))


def test_each_perturbation_changes_images_the_documented_way():
    x = images()
    np.testing.assert_allclose(
        pt.perturb_images(x, "lighting_up", rng("l")), (x * 1.4).clamp(max=1)
    )
    np.testing.assert_allclose(pt.perturb_images(x, "lighting_down", rng("l")), x * 0.6)
    noisy = pt.perturb_images(x, "gaussian", rng("gaussian")) - x
    assert noisy.std().item() == pytest.approx(pt.NOISE_STD, rel=0.1)
    for setting, values in (("salt", {1.0}), ("pepper", {0.0}), ("salt_pepper", {0.0, 1.0})):
        out = pt.perturb_images(x, setting, rng(setting))
        changed = (out != x).any(dim=1)  # a speck changes every channel of its pixel
        assert ((out != x).all(dim=1) == changed).all()
        assert changed.float().mean().item() == pytest.approx(pt.SPECK_SHARE, abs=0.015)
        assert set(out.permute(0, 2, 3, 1)[changed].flatten().tolist()) == values
    assert torch.equal(pt.perturb_images(x, "none", rng("none")), x)
    # the same item key, the same specks: in any batch
    one = pt.perturb_images(x[1:2], "salt", ItemRandom.of(0, "val", "salt", torch.tensor([1])))
    assert torch.equal(one[0], pt.perturb_images(x, "salt", rng("salt"))[1])


def test_angle_settings_pick_views_within_their_deviation():
    angles = [-45.0, -44.0, -30.0, -20.0, 0.0, 10.0]
    r = ItemRandom.of(0, "val", "angle", torch.arange(200))
    near = pt.deviating_views(angles, -45.0, "angle_25", r, 200)
    far = pt.deviating_views(angles, -45.0, "angle_45", r, 200)
    assert set(near.tolist()) == {1, 2, 3} and set(far.tolist()) == {1, 2, 3, 4}
    with pytest.raises(ValueError, match="needs views 1-25° from -45°"):
        pt.deviating_views([-45.0, 0.0], -45.0, "angle_25", r, 200)


def test_the_regression_recipe_reports_its_table_and_evaluates_under_a_perturbation(
    zoo_home, tmp_path, capsys
):
    from zoo.checkpoint import load
    from zoo.cli import main
    from zoo.recipe import load_recipe
    from zoo.registry import DATAMODULES
    from zoo.runs import fit

    result = fit(load_recipe(RECIPE, tiny(RECIPE, pictures=True)))
    runs = zoo_home / "runs"
    assert (runs / "gasf_features").is_dir()  # its FID stage, fitted first
    metrics = result.metrics["metrics"]
    assert np.isfinite(metrics["test/cnn/fid"]) and np.isfinite(
        metrics["ood_test/train_mean/mae_cCM"]
    )
    assert (result.run.path / "pictures" / "property_estimates.png").is_file()
    checkpoint = str(result.run.best_checkpoint)
    out = zoo_in_process(
        "eval", checkpoint, "task.perturbation=angle_45", "--json", str(tmp_path / "a.json")
    )
    assert out.returncode == 0, out.stderr[-2000:]
    for key in ("test:", "ood_test:", "mean_r2 ↑", "mae_fST ↓", "fid ↓", "train_mean"):
        assert key in out.stdout, key  # the table, one metric a line
    moved = json.loads((tmp_path / "a.json").read_text())
    assert moved["settings"] == {"perturbation": "angle_45"}
    assert moved["metrics"]["test/cnn/mean_mae"] != metrics["test/cnn/mean_mae"]
    # the training mean does not look at the image: no perturbation moves it
    assert moved["metrics"]["test/train_mean/mean_mae"] == pytest.approx(
        metrics["test/train_mean/mean_mae"]
    )
    assert main(["eval", checkpoint, "task.perturbation=fog"]) == 2
    assert "task.perturbation='fog'" in capsys.readouterr().err
    # zoo sample: one val material's estimate, as the task computes it, beside its truth
    assert main(["sample", checkpoint, "--val-index", "1", "--out", str(tmp_path / "s")]) == 0
    record = json.loads((tmp_path / "s" / "val_0001.json").read_text())
    task = load(checkpoint)
    data = DATAMODULES.build(load_recipe(RECIPE, tiny(RECIPE)).cfg["data"], "data")
    data.setup()
    item = data.dataset("val")[1]
    with torch.no_grad():
        expected = task.net(item["image"][None])[0]
    assert list(record["estimate"]) == list(PROPERTY_NAMES)
    np.testing.assert_allclose(list(record["estimate"].values()), expected.numpy(), atol=1e-3)
    np.testing.assert_allclose(list(record["true"].values()), item["target"].numpy(), atol=1e-3)
    assert (tmp_path / "s" / "val_0001.png").is_file()


def test_a_row_without_items_holds_states_of_the_shapes_the_others_sync():
    """A process that sees no item of a split still synchronises its states with the others':
    they must have the shapes an update gives them."""
    empty = PropertyRowMetrics(PROPERTY_NAMES, Flatten())
    used = PropertyRowMetrics(PROPERTY_NAMES, Flatten())
    used.update(
        torch.rand(4, 15), torch.rand(4, 15), torch.rand(4, 1, 8, 8), torch.rand(4, 1, 8, 8)
    )
    for metric in ("r2", "mae"):
        for state in getattr(used, metric)._defaults:
            a, b = getattr(getattr(empty, metric), state), getattr(getattr(used, metric), state)
            assert a.shape == b.shape, (metric, state)
    empty.reset()
    assert empty.r2.sum_error.shape == (15,)
    assert empty.fid.orig_dtype == torch.float32  # FID's compute reads it; update sets it
