"""The main job at tiny size: VAE, warm-init and Gaussian flow stages, evaluation and sampling."""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import REPO, ZOO, tiny, zoo_at, zoo_in_process

from zoo.recipe import load_recipe
from zoo.run_folder import RunFolder

ROWS = ("flow_gaussian", "flow_warm", "vae_recon", "random_latent", "nearest_shape")
SHAPE_METRICS = ("iou", "chamfer", "extdf", "rayv")


@dataclass
class MainRun:
    run: RunFolder
    console: str  # what `zoo fit` printed, stdout and stderr


@pytest.fixture(scope="module")
def main_run(tmp_path_factory, shared_cache):
    """The main job at tiny size, run as a user runs it: `zoo fit` in a process of its own."""
    home = tmp_path_factory.mktemp("main-job")
    overrides = tiny("recipes/cond_fm_contacts.yaml")
    done = subprocess.run(
        [ZOO, "fit", "recipes/cond_fm_contacts.yaml", *overrides],
        cwd=REPO,
        env={**os.environ, "ZOO_HOME": str(home), "ZOO_CACHE": str(shared_cache)},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    os.environ["ZOO_HOME"], old = str(home), os.environ.get("ZOO_HOME")
    try:
        run = RunFolder.of(load_recipe("recipes/cond_fm_contacts.yaml", overrides))
    finally:
        os.environ.pop("ZOO_HOME") if old is None else os.environ.update(ZOO_HOME=old)
    return home, MainRun(run, done.stdout + done.stderr), done.stderr.splitlines()


def test_required_stages_run_once_and_share_the_vae(main_run):
    home, result, messages = main_run
    assert any("requires.vae: no finished vae_occupancy run" in m for m in messages)
    assert any("requires.warm: no finished cond_fm_contacts_warm run" in m for m in messages)
    assert any(
        "requires.vae: reusing vae_occupancy run" in m for m in messages
    )  # the warm stage's VAE
    assert len(list((home / "runs" / "vae_occupancy").iterdir())) == 1


def test_metrics_table_has_every_row_on_both_splits(main_run):
    _, result, _ = main_run
    saved = json.loads(result.run.metrics_file.read_text())["metrics"]
    for split in ("test", "ood_test"):
        for row in ROWS:
            for metric in SHAPE_METRICS:
                value = saved[f"{split}/{row}/{metric}"]
                assert value is not None and value >= 0, (split, row, metric)


def test_the_table_gives_paired_differences_against_retrieval(main_run):
    _, result, _ = main_run
    saved = json.loads(result.run.metrics_file.read_text())["metrics"]
    for split in ("test", "ood_test"):
        for versus in ("nearest_shape", "flow_warm"):
            for metric in ("iou", "extdf", "rayv"):
                key = f"{split}_difference/model_vs_{versus}/{metric}"
                mean, low, high = saved[key], saved[f"{key}_low"], saved[f"{key}_high"]
                # every shape has both values: the mean difference is the difference of means
                expected = (
                    saved[f"{split}/flow_gaussian/{metric}"] - saved[f"{split}/{versus}/{metric}"]
                )
                assert mean == pytest.approx(expected, abs=1e-5), key
                assert low <= mean <= high, key
    assert "test_difference" in result.console and "model_vs_nearest_shape" in result.console


def test_pictures_are_written(main_run):
    _, result, _ = main_run
    pictures = list((result.run.path / "pictures").glob("test_*.png"))
    assert pictures and all(p.stat().st_size > 10_000 for p in pictures)


def sample(home: Path, *args: str) -> subprocess.CompletedProcess:
    return zoo_at(home, "sample", *args)


def test_sample_from_a_val_grasp_writes_mesh_grid_and_picture(main_run, tmp_path):
    home, result, _ = main_run
    out = sample(
        home,
        str(result.run.best_checkpoint),
        "--val-index",
        "0",
        "--samples",
        "2",
        "--resolution",
        "16",
        "--out",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stderr
    import numpy as np

    grid = np.load(tmp_path / "val_0000.npz")
    assert grid["probability"].shape == (16, 16, 16) and grid["latents"].shape == (2, 32)
    assert grid["probability"].min() >= 0 and grid["probability"].max() <= 1
    assert (tmp_path / "val_0000.png").stat().st_size > 10_000


@pytest.mark.slow  # issue 37: the fast suite's budget; its command has fast tests
def test_sample_refuses_bad_grasps_and_other_checkpoints_writing_nothing(main_run, tmp_path):
    home, result, _ = main_run
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"contacts": [[0, 0, 2.0]], "normals": [[0, 0, 1]]}))
    out_dir = tmp_path / "out"
    out = sample(home, str(result.run.best_checkpoint), "--grasp", str(bad), "--out", str(out_dir))
    assert out.returncode == 2 and "outside the cube" in out.stderr and not out_dir.exists()
    vae_ckpt = next((home / "runs" / "vae_occupancy").glob("*/checkpoints/best.ckpt"))
    out = sample(home, str(vae_ckpt), "--val-index", "0", "--out", str(out_dir))
    assert out.returncode == 2 and "task/vae checkpoint, which has no sampler" in out.stderr
    assert not out_dir.exists()
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_denoiser_size_in_the_recipe_must_agree_with_what_the_task_supplies(zoo_home):
    def show(*overrides: str) -> subprocess.CompletedProcess:
        # the warm stage's condition goes through the VAE encoder, whose latent_dim it supplies
        return zoo_in_process("show", "recipes/cond_fm_contacts_warm.yaml", *overrides)

    # the sizes a recipe wrote before the task supplied them still work where they agree
    assert show("task.denoiser.dim=32", "task.denoiser.cond_dim=128").returncode == 0
    out = show("task.denoiser.dim=7")
    assert out.returncode == 2
    assert "task.denoiser.dim: the recipe says 7 but the task supplies 32" in out.stderr
    out = show("task.conditioner.latent_dim=16")
    assert out.returncode == 2
    assert "task.conditioner.latent_dim: the recipe says 16 but the task supplies 32" in out.stderr


def test_the_console_of_a_fit_carries_no_message_a_user_cannot_act_on(main_run):
    _, result, _ = main_run
    console = result.console
    assert "epoch 0 step 1: train/loss" in console  # zoo's own summary line is there
    for noise in (
        "is smaller than the logging interval",  # zoo sets it from the epoch length
        "module(s) in eval mode",  # the frozen VAE, on purpose
        "Tip: For seamless cloud logging",  # an advertisement
        "LeafSpec",  # Lightning's own deprecated call
    ):
        assert noise not in console, noise


def test_eval_of_the_flow_checkpoint_prints_the_table_with_the_compared_rows(main_run, tmp_path):
    home, result, _ = main_run
    out = zoo_at(
        home, "eval", str(result.run.best_checkpoint), "--json", str(tmp_path / "eval.json")
    )
    assert out.returncode == 0, out.stderr
    assert "ood_test:" in out.stdout and "iou ↑" in out.stdout and "chamfer ↓" in out.stdout
    for row in ROWS:  # flow_warm, the compared stage, among them
        assert f"  {row} " in out.stdout, row
    # the fit's own evaluation and `zoo eval` of its checkpoint draw the same random numbers
    evaluated = json.loads((tmp_path / "eval.json").read_text())["metrics"]
    fitted = json.loads(result.run.metrics_file.read_text())["metrics"]
    assert set(evaluated) == set(fitted) and "test/flow_warm/iou" in evaluated
    for key, value in fitted.items():
        if value is None:  # undefined at this size (too few shapes), null in JSON
            assert evaluated[key] is None, key
        else:
            assert evaluated[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key


def test_eval_on_the_tuning_splits_chooses_a_setting_without_touching_test(main_run, tmp_path):
    home, result, _ = main_run
    checkpoint = str(result.run.best_checkpoint)
    out = zoo_at(home, "eval", checkpoint, "task.sample_temperature=1.0", "--split", "val",
                 "--split", "ood_val", "--json", str(tmp_path / "val.json"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "val.json").read_text())
    assert record["splits"] == ["val", "ood_val"]
    assert {k.split("/")[0] for k in record["metrics"]} == {
        "val", "ood_val", "val_difference", "ood_val_difference"
    }  # fmt: skip
    wrong = zoo_at(home, "eval", checkpoint, "--split", "heldout")
    assert wrong.returncode == 2
    assert "split(s) heldout not in this data; it has val, test, ood_val, ood_test" in wrong.stderr


@pytest.mark.slow  # issue 37: the fast suite's budget; its command has fast tests
def test_eval_names_the_compared_stage_it_cannot_find(main_run, tmp_path):
    _, result, _ = main_run
    out = subprocess.run(
        [ZOO, "eval", str(result.run.best_checkpoint)],
        capture_output=True,
        text=True,
        env={**os.environ, "ZOO_HOME": str(tmp_path / "elsewhere")},
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr  # found beside the checkpoint, in its own runs folder
    lone = tmp_path / "lone" / "best.ckpt"
    lone.parent.mkdir()
    lone.write_bytes(result.run.best_checkpoint.read_bytes())
    out = subprocess.run(
        [ZOO, "eval", str(lone)],
        capture_output=True,
        text=True,
        env={**os.environ, "ZOO_HOME": str(tmp_path / "elsewhere")},
    )
    assert out.returncode != 0
    assert "requires.warm stage (cond_fm_contacts_warm" in out.stderr and "ZOO_HOME" in out.stderr


def _two_touch_files(tmp_path: Path) -> list[Path]:
    """Two simulated grasps of one procedural shape as grasp files, with their free space."""
    import numpy as np

    from zoo.geometry import OccupancyOracle, make_shape
    from zoo.systems.shape_from_grasp.grasp_file import write_grasp_file
    from zoo.systems.shape_from_grasp.grasp_simulation import simulate_grasps

    mesh = make_shape("box", np.random.default_rng(5))
    grasps = simulate_grasps(mesh, OccupancyOracle(mesh), np.random.default_rng(0), 2, n_free=8)
    return [write_grasp_file(tmp_path / f"touch{i}.json", g) for i, g in enumerate(grasps)]


def test_sample_unites_several_grasp_files_and_names_the_next_touch(main_run, tmp_path):
    import numpy as np

    from zoo.systems.shape_from_grasp.grasp_file import read_grasp_file

    home, result, _ = main_run
    files = _two_touch_files(tmp_path)
    args = [str(result.run.best_checkpoint), "--grasp", str(files[0]), "--grasp", str(files[1])]
    out = sample(home, *args, "--next-touch", "--samples", "3", "--resolution", "16",
                 "--out", str(tmp_path / "out"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    grid = np.load(tmp_path / "out" / "touch0+1.npz")
    contacts = [read_grasp_file(f)["contacts"] for f in files]
    np.testing.assert_allclose(grid["contacts"], np.concatenate(contacts), atol=1e-6)
    record = json.loads((tmp_path / "out" / "touch0+1_next_touch.json").read_text())
    assert "next touch (contact): candidate" in out.stdout
    assert record["policy"] == "contact"  # the default, chosen on val
    pose = np.array(record["pose"])
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-5)
    # the palm faces the cube's centre from the fixed stand-off, whatever the shape
    np.testing.assert_allclose(pose[:3, 3], -0.55 * np.array(record["approach"]), atol=1e-5)
    assert 0 <= record["candidate"] < record["candidates"]
    assert record["score"] >= record["median_score"]
    out = sample(home, *args, "--next-touch", "--policy", "active", "--samples", "3",
                 "--resolution", "16", "--out", str(tmp_path / "active"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    active = json.loads((tmp_path / "active" / "touch0+1_next_touch.json").read_text())
    assert active["policy"] == "active" and active["score"] <= 0.25  # p (1 - p) is at most 1/4


def test_touches_writes_the_table_the_plot_and_the_values(main_run, tmp_path):
    home, result, _ = main_run
    out_dir = tmp_path / "touches"
    done = zoo_at(home, "touches", str(result.run.best_checkpoint), "task.refine_steps=2",
                  "--touches", "2", "--samples", "2", "--shapes", "2", "--oracle-shapes", "1",
                  "--out", str(out_dir))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    record = json.loads((out_dir / "touches.json").read_text())
    # the tiny data's test split holds one shape
    assert record["shapes"] == {"test": 1, "ood_test": 2} and record["refine_steps"] == 2
    cells = {(v["split"], v["policy"], v["touches"], v["estimate"]): v for v in record["values"]}
    assert record["estimates"] == ["model", "model_unrefined", "retrieval", "retrieval_vae"]
    # splits x (policies x touches x estimates + the oracle's model rows + the ceiling)
    assert len(cells) == 2 * (3 * 2 * 4 + 2 + 1)
    assert all(0 <= v["iou"] <= 1 and v["chamfer"] >= 0 for v in record["values"])
    for split in ("test", "ood_test"):
        # touch 1 is the same candidate for every policy: the same estimate
        for policy in ("active", "contact"):
            assert cells[(split, policy, 1, "model")] == {
                **cells[(split, "random", 1, "model")],
                "policy": policy,
            }
        assert (split, "ceiling", 0, "vae_recon") in cells
    # the oracle ran on the first shape alone, and is compared with active there; its first
    # touch is the policies' (the same estimate: a difference of 0)
    versus = {(d["split"], d["policy"], d["versus"], d["touches"]): d
              for d in record["differences"]}  # fmt: skip
    assert versus[("ood_test", "active", "oracle", 2)]["shapes"] == 1
    assert versus[("ood_test", "contact", "oracle", 1)]["iou"] == 0
    assert versus[("ood_test", "active", "vae_recon", 2)]["shapes"] == 2
    # a policy after 2 touches minus itself after 2 touches, and contact minus active's
    assert versus[("test", "contact", "touch_2", 2)]["iou"] == 0
    gap = (cells[("test", "contact", 2, "model")]["iou"]
           - cells[("test", "active", 2, "model")]["iou"])  # fmt: skip
    assert versus[("test", "contact", "active", 2)]["iou"] == pytest.approx(gap, abs=1e-6)
    table = (out_dir / "touches_table.md").read_text()
    assert "| active | model |" in table and "| ceiling | vae_recon |" in table
    assert "| contact | model |" in table
    assert "| active | oracle policy (its shapes) | 1 |" in table
    # the command that made it heads it, as zoo compare's tables (docs/results traces numbers)
    assert table.startswith(
        f"Made by `zoo touches {result.run.best_checkpoint} task.refine_steps=2"
    )
    assert table.splitlines()[0].endswith(f"--oracle-shapes 1 --out {out_dir}`")
    assert (out_dir / "touches.png").stat().st_size > 10_000
    assert len((out_dir / "touches_table.csv").read_text().splitlines()) == 1 + len(cells)
    # the per-shape IoU of every model row, in shape order (the tiny test split: one shape)
    assert len(record["per_shape_iou"]["ood_test/contact/2/model"]) == 2
    assert record["per_shape_iou"]["test/active/1/model"] == [
        pytest.approx(cells[("test", "active", 1, "model")]["iou"], abs=1e-5)
    ]


def test_touches_pools_several_checkpoints_and_pairs_them_with_an_earlier_run(main_run, tmp_path):
    home, result, _ = main_run
    checkpoint = str(result.run.best_checkpoint)
    settings = ["--touches", "2", "--samples", "2", "--shapes", "2", "--split", "ood_test"]
    done = zoo_at(home, "touches", checkpoint, *settings, "--out", str(tmp_path / "one"))
    assert done.returncode == 0, done.stderr[-3000:]
    one = json.loads((tmp_path / "one" / "touches.json").read_text())
    # the same checkpoint twice is two seeds of one model, run side by side in two processes:
    # each pooled value is its value from the run in this process, with a spread of 0; paired
    # with itself (--record), every difference is 0
    one_file = str(tmp_path / "one" / "touches.json")
    done = zoo_at(home, "touches", checkpoint, checkpoint, *settings, "--versus", one_file,
                  "--out", str(tmp_path / "two"))  # fmt: skip
    assert done.returncode == 2 and "--versus holds 1 seeds, this run 2" in done.stderr
    assert "touches on" not in done.stderr  # refused before anything ran
    done = zoo_at(home, "touches", checkpoint, checkpoint, *settings, "--workers", "2",
                  "--out", str(tmp_path / "two"))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    two = json.loads((tmp_path / "two" / "touches.json").read_text())
    assert two["seeds"] == 2 and len(two["runs"]) == 2
    mean = {(v["policy"], v["touches"], v["estimate"]): v for v in two["values"]}
    for v in one["values"]:
        pooled = mean[(v["policy"], v["touches"], v["estimate"])]
        assert pooled["iou"] == pytest.approx(v["iou"]) and pooled["iou_sd"] == pytest.approx(0)
    # an earlier run's files written again with --versus's differences, nothing run
    two_file = str(tmp_path / "two" / "touches.json")
    done = zoo_at(home, "touches", "--record", two_file, "--versus", two_file,
                  "--out", str(tmp_path / "again"))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert "touches on" not in done.stderr
    again = json.loads((tmp_path / "again" / "touches.json").read_text())
    assert again["values"] == two["values"]
    versus = [d for d in again["differences"] if d["versus"] == "earlier"]
    assert {(d["policy"], d["touches"]) for d in versus} == {
        (p, k) for p in ("active", "contact", "random") for k in (1, 2)
    }
    assert all(d["iou"] == d["iou_low"] == d["iou_high"] == 0 for d in versus)
    table = (tmp_path / "again" / "touches_table.md").read_text()
    assert "| random | the --versus run's model (same policy) | 2 |" in table
    first_line = table.splitlines()[0]
    assert first_line.startswith(f"Made by `zoo touches {checkpoint} {checkpoint}")
    assert first_line.endswith(f", then `zoo touches --record {two_file} --versus {two_file} "
                               f"--out {tmp_path / 'again'}`")  # fmt: skip


def test_eval_with_refinement_adds_the_refined_row_and_its_paired_difference(main_run, tmp_path):
    home, result, _ = main_run
    out = zoo_at(home, "eval", str(result.run.best_checkpoint), "task.refine_steps=3",
                 "--json", str(tmp_path / "eval.json"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    refined = json.loads((tmp_path / "eval.json").read_text())["metrics"]
    fitted = json.loads(result.run.metrics_file.read_text())["metrics"]
    for split in ("test", "ood_test"):
        assert 0 <= refined[f"{split}/flow_gaussian_refined/iou"] <= 1
        # the unrefined row is the fit's own: refinement is a row beside the model, not instead
        assert refined[f"{split}/flow_gaussian/iou"] == pytest.approx(
            fitted[f"{split}/flow_gaussian/iou"], abs=1e-9
        )
        key = f"{split}_difference/model_vs_flow_gaussian_refined/iou"
        expected = (
            refined[f"{split}/flow_gaussian/iou"] - refined[f"{split}/flow_gaussian_refined/iou"]
        )
        assert refined[key] == pytest.approx(expected, abs=1e-5)
    assert "flow_gaussian_refined" in out.stdout
