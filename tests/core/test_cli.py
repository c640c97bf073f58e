"""The command line: exit statuses, one-line errors, nothing written on failure. The commands
run in this process (``zoo.cli.main``, what the console script calls); the traceback and the
import-free listing are checked in processes of their own."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import TINY, zoo_env, zoo_in_process

from zoo.cli import main
from zoo.errors import RecipeError


def zoo_cli(home: Path, *args: str) -> subprocess.CompletedProcess:
    """``zoo *args`` in this process (its exit code and output), ZOO_HOME ``home``."""
    assert os.environ.get("ZOO_HOME") == str(home)  # the zoo_home fixture's
    return zoo_in_process(*args)


@pytest.mark.parametrize(
    "recipe_text, overrides, message",
    [
        ("task: {name: vae\n", [], "malformed YAML at line"),
        ("data: {name: grasps}\ntask: {name: vea}\n", [], "unknown task 'vea'; did you mean 'vae'"),
        (
            "data: {name: grasps}\ntask: {name: vae, vae: {name: occupancy, hiden: 3}}\n",
            [],
            "task.vae.hiden: unknown key for vae/occupancy; did you mean 'hidden'",
        ),
        (
            "data: {name: grasps}\ntask: {name: vae}\n",
            [],
            "task: missing required key vae for task/vae",
        ),
        (
            "data: {name: grasps, n_shapes: many}\ntask: {name: vae, vae: {name: occupancy}}\n",
            [],
            "data.n_shapes: expected int",
        ),
        (
            "data: {name: grasps}\ntask: {name: vae, vae: {name: occupancy}}\n",
            ["trainer.max_stepz=3"],
            "trainer.max_stepz: unknown key for lightning.Trainer; did you mean 'max_steps'",
        ),
        (
            "data: {name: grasps, n_uniform: 8, n_surface: 8}\ntask: {name: vae, vae: {name: occupancy}, encode_points: 12, decode_points: 12, cross_view: true}\n",
            [],
            "task.encode_points \\+ task.decode_points = 24",
        ),
    ],
)
def test_bad_recipes_exit_2_with_one_line_and_write_nothing(
    tmp_path, zoo_home, recipe_text, overrides, message
):
    recipe = tmp_path / "bad.yaml"
    recipe.write_text(recipe_text)
    out = zoo_cli(zoo_home, "fit", str(recipe), *overrides)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zoo: error: "), out.stderr
    assert re.search(message, lines[0]), lines[0]
    assert "Traceback" not in out.stderr
    assert not (zoo_home / "runs").exists()


def test_touches_refuses_fewer_than_one_worker_before_loading_anything(tmp_path, zoo_home):
    out = zoo_cli(zoo_home, "touches", str(tmp_path / "missing.ckpt"), "--workers", "0")
    assert out.returncode == 2 and "--workers must be at least 1, got 0" in out.stderr


def test_missing_recipe_exits_2(zoo_home):
    out = zoo_cli(zoo_home, "fit", "recipes/nope.yaml")
    assert out.returncode == 2 and "recipe file not found: recipes/nope.yaml" in out.stderr


def test_debug_shows_the_traceback(zoo_home):
    # with --debug the error is not caught: the interpreter prints its traceback
    with pytest.raises(RecipeError, match="nope.yaml"):
        main(["--debug", "show", "recipes/nope.yaml"])


def test_show_prints_resolved_recipe_and_hashes(zoo_home):
    out = zoo_cli(zoo_home, "show", "recipes/vae_occupancy.yaml", "task.vae.hidden=64")
    assert out.returncode == 0, out.stderr
    assert "hidden: 64" in out.stdout and "# hash: " in out.stdout and "# data: " in out.stdout


def test_list_filters(zoo_home):
    out = zoo_cli(zoo_home, "list", "vae/*")
    assert out.returncode == 0
    assert out.stdout.split()[0:2] == ["vae/occupancy", "zoo"]


def test_fit_then_runs_lists_it(zoo_home):
    out = zoo_cli(zoo_home, "fit", "recipes/vae_occupancy.yaml", *TINY)
    assert out.returncode == 0, out.stderr
    assert "test/iou" in out.stdout and "ood_test/iou" in out.stdout
    runs = zoo_cli(zoo_home, "runs")
    assert "vae_occupancy" in runs.stdout and "finished" in runs.stdout
    again = zoo_cli(zoo_home, "fit", "recipes/vae_occupancy.yaml", *TINY)
    assert again.returncode == 0 and "already finished" in again.stderr


class _RunsCode:
    def __reduce__(self):
        return (print, ("this ran on load",))


def test_eval_rejects_missing_unreadable_foreign_and_malicious_checkpoints(tmp_path, zoo_home):
    import torch

    garbage = tmp_path / "garbage.ckpt"
    garbage.write_bytes(b"not a checkpoint")
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}}, foreign)
    malicious = tmp_path / "malicious.ckpt"
    torch.save({"zoo": {"recipe": "x"}, "payload": _RunsCode()}, malicious)
    cases = [
        (tmp_path / "missing.ckpt", "checkpoint not found"),
        (garbage, "cannot read checkpoint"),
        (foreign, "is not a zoo checkpoint"),
        (malicious, "cannot read checkpoint"),
    ]
    for path, message in cases:
        out = zoo_cli(zoo_home, "eval", str(path))
        assert out.returncode == 2 and message in out.stderr, (path, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and "this ran on load" not in out.stdout


def test_eval_of_a_finished_run_reproduces_its_metrics(zoo_home):
    import json

    from zoo.recipe import load_recipe
    from zoo.runs import RunFolder

    assert zoo_cli(zoo_home, "fit", "recipes/vae_occupancy.yaml", *TINY).returncode == 0
    run = RunFolder.of(load_recipe("recipes/vae_occupancy.yaml", TINY))
    saved = json.loads(run.metrics_file.read_text())["metrics"]
    out = zoo_cli(zoo_home, "eval", str(run.best_checkpoint))
    assert out.returncode == 0, out.stderr
    for key in ("test/iou", "ood_test/iou", "test/bce"):
        line = next(ln for ln in out.stdout.splitlines() if ln.split()[0] == key)
        assert abs(float(line.split()[1]) - saved[key]) < 1e-4


@pytest.mark.parametrize("args", [["--help"], ["list"], ["list", "--kinds"], ["runs"]])
def test_listing_commands_answer_without_importing_torch(zoo_home, args):
    """`zoo --help`, `zoo list` and `zoo runs` read files only: importing torch alone takes
    1.5 s here (benchmarks/cli_startup.py times them)."""
    run = zoo_home / "runs" / "vae_occupancy" / "0123456789ab"
    run.mkdir(parents=True)
    (run / "recipe.yaml").write_text("name: vae_occupancy\n")
    (run / "metrics.json").write_text('{"metrics": {"val/iou": 0.5}}')
    code = (
        "import sys\nfrom zoo.cli import main\ntry:\n    main(sys.argv[1:])\n"
        "except SystemExit:\n    pass\n"
        "print('heavy:', sorted(m for m in ('torch', 'lightning', 'numpy') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=zoo_env(zoo_home)
    )
    assert out.returncode == 0, out.stderr
    assert "heavy: []" in out.stdout, out.stdout
    if args == ["runs"]:
        assert "0123456789ab  finished" in out.stdout and "val/iou 0.5000" in out.stdout
