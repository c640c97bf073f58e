"""Nothing that zoo reads runs code: checkpoints, prepared-data caches, grasp files, recipes.

Plugins are code by design; `zoo list` shows what each would import before importing it
(tests/core/test_plugins.py).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pathlib
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY
from omegaconf import OmegaConf

import zoo
from zoo.cli import main
from zoo.errors import RecipeError, RegistryError, UsageError, ZooError
from zoo.recipe import load_recipe
from zoo.runs import compose


class TouchOnLoad:
    """Unpickling this creates ``marker``: what a malicious checkpoint would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


class SystemOnLoad(TouchOnLoad):
    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(autouse=True)
def fresh_zoo_log_handler():
    """`zoo.cli.main` binds its log handler to the stderr of the first test that calls it;
    give each test its own so that capsys sees the messages."""
    logger = logging.getLogger("zoo")
    saved = logger.handlers[:]
    logger.handlers.clear()
    yield
    logger.handlers[:] = saved


@pytest.fixture(params=[TouchOnLoad, SystemOnLoad], ids=["path_touch", "os_system"])
def crafted(request, tmp_path: Path) -> tuple[Path, Path]:
    """A checkpoint that looks like zoo's and would run code when unpickled; and its marker."""
    marker = tmp_path / "pwned"
    payload = {
        "zoo": {"recipe": "task: {name: vae}\ndata: {name: grasps}\n", "hash": "0" * 12},
        "state_dict": {"w": torch.zeros(2)},
        "hyper_parameters": request.param(marker),
    }
    path = tmp_path / "crafted.ckpt"
    torch.save(payload, path)
    return path, marker


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines and lines[-1].startswith("zoo: error:"), err
    assert "Traceback" not in err, err
    return lines[-1]


# -- checkpoints ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [["eval", "{ckpt}"], ["sample", "{ckpt}", "--val-index", "0"]],
    ids=["eval", "sample"],
)
def test_cli_refuses_a_checkpoint_whose_pickle_runs_code(crafted, argv, tmp_path, capsys):
    ckpt, marker = crafted
    args = [a.format(ckpt=ckpt) for a in argv]
    code = main([*args, *(["--out", str(tmp_path / "out")] if args[0] == "sample" else [])])
    line = one_line_error(capsys)
    assert code == 2
    assert f"cannot read checkpoint {ckpt}: refused" in line
    assert "zoo runs no code from a checkpoint" in line
    assert "weights_only" not in line  # no advice to turn the protection off
    assert not marker.exists()


def test_zoo_load_refuses_a_checkpoint_whose_pickle_runs_code(crafted):
    ckpt, marker = crafted
    with pytest.raises(
        UsageError, match="cannot read checkpoint .*: refused, .*runs no code from a checkpoint"
    ):
        zoo.load(ckpt)
    assert not marker.exists()


def test_checkpoint_without_weights_is_not_a_zoo_checkpoint(tmp_path, capsys):
    path = tmp_path / "plain.ckpt"
    torch.save({"zoo": {"recipe": "task: {name: vae}\n"}}, path)
    assert main(["eval", str(path)]) == 2
    assert "is not a zoo checkpoint (it carries no state_dict" in one_line_error(capsys)


# -- prepared data and grasp files ----------------------------------------------------------------


def test_prepared_data_cache_with_an_object_array_is_refused(tmp_path):
    # a real tiny cache, its train split given an object array that would run code, and its
    # meta.json made to match (checksums guard against damage, not against an attacker)
    from zoo.systems.shape_from_grasp.grasp_data import load_prepared

    datamodule = compose(load_recipe("recipes/vae_occupancy.yaml", TINY)).datamodule
    folder = tmp_path / "prepared"
    shutil.copytree(datamodule.prepare_data(), folder)
    marker = tmp_path / "pwned"
    with np.load(folder / "train.npz", allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["evil"] = np.empty(1, dtype=object)
    arrays["evil"][0] = TouchOnLoad(marker)
    np.savez(folder / "train.npz", **arrays)
    meta = json.loads((folder / "meta.json").read_text())
    if "files" in meta:
        data = (folder / "train.npz").read_bytes()
        meta["files"]["train.npz"] = {
            "bytes": len(data),
            "sha256": hashlib.sha256(data).hexdigest(),
        }
        (folder / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ZooError, match="allow_pickle=False.*delete it to rebuild"):
        load_prepared(folder)
    assert not marker.exists()


def test_grasp_file_with_an_object_array_is_refused(tmp_path):
    from zoo.systems.shape_from_grasp.grasp_file import GraspFileError, read_grasp_file

    marker = tmp_path / "pwned"
    evil = np.empty(1, dtype=object)
    evil[0] = TouchOnLoad(marker)
    path = tmp_path / "grasp.npz"
    np.savez(path, contacts=evil, normals=np.zeros((1, 3)))
    with pytest.raises(GraspFileError, match="cannot read the grasp"):
        read_grasp_file(path)
    assert not marker.exists()


# -- recipes --------------------------------------------------------------------------------------

RECIPE = "data: {name: grasps, n_shapes: 8}\ntask: {name: vae, lr: 0.01}\nlogger: none\n"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "r.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "value, resolver",
    [
        ("${oc.env:HOME}", "oc.env"),
        ("a_${oc.env:HOME}", "oc.env"),  # inside text
        ("${oc.select:data.n_shapes,${oc.env:HOME}}", "oc.env"),  # nested in an allowed one
        ("${oc.env:${data.name}}", "oc.env"),
        ("${oc.decode:'{a: 1}'}", "oc.decode"),
        ("${oc.create:{a: 1}}", "oc.create"),
        ("${oc.deprecated:data.name}", "oc.deprecated"),
        ("${${data.name}:1}", "${data.name}"),  # a resolver named by a link
    ],
)
def test_recipe_resolvers_other_than_the_allowed_ones_are_refused(tmp_path, value, resolver):
    path = write(tmp_path, RECIPE + f"description: {json.dumps(value)}\n")
    with pytest.raises(RecipeError) as err:
        load_recipe(path)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: description: resolver {resolver!r}")
    assert "write the value itself" in message


def test_oc_env_on_the_command_line_is_refused_and_never_read(tmp_path, monkeypatch):
    monkeypatch.setenv("ZOO_TEST_SECRET", "hunter2")
    path = write(tmp_path, RECIPE)
    with pytest.raises(RecipeError, match="override 'task.lr=.*': task.lr: resolver 'oc.env'"):
        load_recipe(path, ["task.lr=${oc.env:ZOO_TEST_SECRET}"])
    with pytest.raises(RecipeError) as err:
        load_recipe(path, ["description=${oc.env:ZOO_TEST_SECRET}"])
    assert "hunter2" not in str(err.value)


def test_a_globally_registered_resolver_is_refused_and_never_runs(tmp_path):
    calls: list[str] = []
    with warnings.catch_warnings():  # OmegaConf 2.4 renamed it register_resolver
        warnings.simplefilter("ignore", UserWarning)
        OmegaConf.register_new_resolver("zoo_test_evil", lambda x: calls.append(x) or 1)
    try:
        for text in (
            RECIPE + "seed: ${zoo_test_evil:1}\n",
            RECIPE.replace("lr: 0.01", "lr: '${oc.select:nowhere,${zoo_test_evil:2}}'"),
            "base: [r.yaml]\nname: '${zoo_test_evil:3}'\n",  # read while composing
        ):
            (tmp_path / "r.yaml").write_text(RECIPE)
            child = tmp_path / "child.yaml"
            child.write_text(text)
            with pytest.raises(RecipeError, match="resolver 'zoo_test_evil'"):
                load_recipe(child)
        with pytest.raises(RecipeError, match="resolver 'zoo_test_evil'"):
            load_recipe(tmp_path / "r.yaml", ["task.lr=${zoo_test_evil:4}"])
    finally:
        OmegaConf.clear_resolver("zoo_test_evil")
    assert calls == []


def test_links_and_allowed_resolvers_still_resolve(tmp_path):
    path = write(
        tmp_path,
        RECIPE
        + "seed: ${data.n_shapes}\n"
        + "description: 'lr ${task.lr}, ${oc.select:task.missing,none}, escaped \\${not.a.link}'\n"
        + "trainer: {max_steps: '${oc.select:data.n_shapes,1}'}\n",
    )
    cfg = load_recipe(path, ["task.kl_weight=${task.lr}"]).cfg
    assert cfg["seed"] == 8 and cfg["trainer"]["max_steps"] == 8
    assert cfg["task"]["kl_weight"] == 0.01
    assert cfg["description"] == "lr 0.01, none, escaped ${not.a.link}"


def test_resolved_text_of_a_required_stage_is_not_interpolated_again(tmp_path):
    (tmp_path / "stage.yaml").write_text(
        RECIPE + "description: 'costs \\${HOME} and \\${oc.env:X}'\n"
    )
    path = write(
        tmp_path, "requires: {vae: stage.yaml}\ndata: ${requires.vae.data}\ntask: {name: vae}\n"
    )
    recipe = load_recipe(path)
    assert recipe.cfg["requires"]["vae"]["description"] == "costs ${HOME} and ${oc.env:X}"


@pytest.mark.parametrize(
    "node, message",
    [
        (
            "{name: os.system}",
            r"unknown task 'os.system'; .*registered tasks: .*latent_flow, .*vae",
        ),
        ("{name: 'builtins:eval'}", r"unknown task 'builtins:eval'"),
        ("{_target_: os.system, command: touch pwned}", r"task: a task node needs `name:`"),
        ("{name: vae, _target_: os.system}", r"task._target_: unknown key for task/vae"),
    ],
)
def test_recipe_nodes_name_registered_components_not_import_paths(tmp_path, node, message):
    path = write(tmp_path, RECIPE.replace("{name: vae, lr: 0.01}", node))
    with pytest.raises(RegistryError, match=message):
        compose(load_recipe(path))
    assert not (tmp_path / "pwned").exists()


def test_zoo_show_of_an_import_path_exits_with_one_line(tmp_path, capsys):
    path = write(tmp_path, RECIPE.replace("{name: vae, lr: 0.01}", "{name: os.system}"))
    assert main(["show", str(path)]) == 2
    assert "unknown task 'os.system'" in one_line_error(capsys)
