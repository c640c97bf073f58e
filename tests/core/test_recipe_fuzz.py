"""Fuzzing recipes: every recipe, however wrong, trains or fails with one line.

Each example is one of the tiny test recipes (tests/conftest.py ``tiny``) with random edits:
other components from the registry, unknown keys, wrong-typed, negative, huge or missing values
(``???``, null, deleted keys), in the file and on the command line. It runs through the
command line's own entry (``zoo.cli.main(["fit", ...])``) with its own ``ZOO_HOME`` and must
either fit (status 0, a finished run) or exit with status 1 or 2 and one ``zoo: error:`` line,
no traceback, within a time limit, leaving no half-written run folder behind.

The fast test makes one edit per example that composing must refuse (so nothing trains); the
slow one makes one or two edits of any sort: about one example in eight trains a step, the rest
fail (``pytest -m slow --hypothesis-show-statistics`` counts the exit statuses). Values that
would take minutes or gigabytes (the full dataset, DDP on a CPU, UNet levels) are left out; an
address-space cap catches the sizes that slip through.
"""

from __future__ import annotations

import json
import logging
import resource
import signal
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import REPO, tiny
from hypothesis import HealthCheck, assume, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from zoo.cli import main
from zoo.recipe import find_recipe_file, load_recipe
from zoo.registry import registry

RECIPES = (
    "recipes/vae_occupancy.yaml",
    "recipes/seed000/table1/vae_pos_enc_fourier.yaml",
    "recipes/cond_fm_contacts_warm.yaml",
    "recipes/seed000/table2/uncond_resmlp_fm.yaml",
    "recipes/seed000/table3/cond_hand_config.yaml",
)

# The kind of the component node under each key (``task.denoiser`` holds a denoiser).
NODE_KINDS = {
    "data": "datamodule",
    "task": "task",
    "vae": "vae",
    "encoding": "encoding",
    "denoiser": "denoiser",
    "objective": "objective",
    "conditioner": "conditioner",
}

# Keys where a huge number costs nothing (no tensor, loop or file grows with it).
HUGE_OK = ("seed", "data.seed", "kl_ramp_steps", "warm_sigma", "lr", "weight_decay", "kl_weight")
HUGE_INTS = (2**31, 2**32, 2**63, 10**30)
SMALL_INTS = (-7, -1, 0, 1, 2, 3, 5)
FLOATS = (-1.0, 0.0, 1e-6, 0.5, 2.0, float("nan"), float("inf"))
HUGE_FLOATS = (1e30, -1e30)
STRINGS = ("abc", "", "euler", "heun", "ddim", "eps", "flat", "concat", "max", "box", "warm")
WRONG = ("abc", "", [1, 2], {"a": 1}, [], {}, True, 0.5, "1e-3", None, "???", "${task.lr}")
# Keys whose values would make a step take long, spawn processes (``devices: 5`` on a CPU
# starts DDP, which runs the test command again) or draw pictures: they get these values only.
CAREFUL = {
    "trainer.devices": (1, 0, -2, "abc"),
    "levels": (0, 1, 2, -1),  # UNet1D doubles its channels per level
    "trainer.max_steps": (0, 1, 2, -2),
    "trainer.max_epochs": (0, 1, -2),
    "trainer.check_val_every_n_epoch": (0, 1, -1),
    "num_workers": (-1, 0),
    "prepare_workers": (-1, 0, None),
    "pictures": (0, 1, -1, True, False),
    "n_shapes": (0, 1, 3, 9, -1),
    "grid_resolution": (0, 1, 2, 5, -3),
}
SECTIONS_EXTRA = ("trainr", "model", "callbacks", "requirements")
NAMES_NOT_REGISTERED = ("os.system", "builtins:eval", "torch.nn.Linear", "", "RESMLP")


@dataclass(frozen=True)
class Base:
    """A tiny test recipe: its own file layer, its tiny overrides, its resolved leaves."""

    path: Path
    layer: dict[str, Any]
    overrides: tuple[str, ...]
    leaves: dict[str, Any]
    nodes: dict[str, str]  # component node key -> kind


@dataclass
class Case:
    """One example: a recipe file (a base's layer with edits) and command-line overrides."""

    base: str
    file_edits: list[tuple[str, str, Any]] = field(default_factory=list)
    overrides: list[str] = field(default_factory=list)

    def argv(self, recipe_file: Path) -> list[str]:
        return ["fit", str(recipe_file), *load_base(self.base).overrides, *self.overrides]

    def recipe_text(self) -> str:
        layer = json.loads(json.dumps(load_base(self.base).layer))
        for op, key, value in self.file_edits:
            if op == "delete":
                delete_key(layer, key)
            else:
                set_key(layer, key, value)
        return yaml.safe_dump(layer, sort_keys=False)


# -- the bases ------------------------------------------------------------------------------------


@cache
def load_base(rel: str) -> Base:
    path = REPO / rel
    layer = yaml.safe_load(path.read_text())
    if "base" in layer:
        bases = layer["base"] if isinstance(layer["base"], list) else [layer["base"]]
        layer["base"] = [str(find_recipe_file(b, path.parent).resolve()) for b in bases]
    overrides = [o.replace("max_steps=3", "max_steps=1") for o in tiny(path, pictures=False)]
    recipe = load_recipe(path, overrides)
    if recipe.requires:  # inherited ones too: the edited file lives in another folder
        layer["requires"] = {s: str(Path(r.path).resolve()) for s, r in recipe.requires.items()}
    layer.setdefault("name", path.stem)
    return Base(path, layer, tuple(overrides), dict(leaves(recipe.cfg)), dict(nodes(recipe.cfg)))


def leaves(cfg: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in cfg.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            yield from leaves(value, f"{dotted}.")
        else:
            yield dotted, value


def nodes(cfg: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, str]]:
    for key, value in cfg.items():
        if not isinstance(value, Mapping):
            continue
        dotted = f"{prefix}{key}"
        if key == "requires":  # stages are recipes, not nodes, whatever their names
            for stage, sub in value.items():
                yield from nodes(sub, f"{dotted}.{stage}.")
            continue
        if "name" in value and key in NODE_KINDS:
            yield dotted, NODE_KINDS[key]
        yield from nodes(value, f"{dotted}.")


def set_key(tree: dict[str, Any], key: str, value: Any) -> None:
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(tree.get(part), dict):
            tree[part] = {}  # a scalar or a link on the way is replaced
        tree = tree[part]
    tree[last] = value


def delete_key(tree: dict[str, Any], key: str) -> None:
    *parents, last = key.split(".")
    for part in parents:
        tree = tree.get(part)
        if not isinstance(tree, dict):
            return
    tree.pop(last, None)


def own_keys(tree: Mapping[str, Any], prefix: str = "") -> Iterator[str]:
    for key, value in tree.items():
        yield f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from own_keys(value, f"{prefix}{key}.")


def override(key: str, value: Any) -> str:
    """``key=value`` as a user writes it: the value in YAML flow style (JSON is YAML)."""
    if isinstance(value, float) and value != value:
        return f"{key}=.nan"
    if isinstance(value, float) and abs(value) == float("inf"):
        return f"{key}={'-' if value < 0 else ''}.inf"
    if isinstance(value, str) and (value == "???" or value.startswith("${")):
        return f"{key}={value}"
    return f"{key}={json.dumps(value)}"


# -- strategies -----------------------------------------------------------------------------------


def tail(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def valid_typed(key: str, current: Any) -> st.SearchStrategy[Any]:
    """Values of the current value's type, or close: negative, zero, huge, NaN."""
    for careful, values in CAREFUL.items():
        if key.endswith(careful):
            return st.sampled_from(values)
    if isinstance(current, bool):
        return st.sampled_from([not current, 0, 1, "true"])
    if isinstance(current, int):
        huge = HUGE_INTS if key.endswith(HUGE_OK) else ()
        return st.sampled_from(SMALL_INTS + huge + (1.5,))
    if isinstance(current, float):
        huge = HUGE_FLOATS if key.endswith(HUGE_OK) else ()
        return st.sampled_from(FLOATS + huge + (1, -3))
    if isinstance(current, str):
        return st.sampled_from(STRINGS)
    if isinstance(current, list):
        return st.sampled_from([[], ["box"], [1], ["abc", "abc"], "box"])
    return st.sampled_from(SMALL_INTS[:3] + ("abc", None))


def wrong_typed(current: Any) -> st.SearchStrategy[Any]:
    """Values that no type hint of ``current``'s key accepts (a wrong type, or missing)."""
    if isinstance(current, bool):
        pool = ["abc", [1, 2], {"a": 1}, "???", 0.5]
    elif isinstance(current, (int, float)):
        pool = ["abc", "", [1, 2], {"a": 1}, "???", True, "1e-3"]
    elif isinstance(current, str):
        pool = [[1, 2], {"a": 1}, [], "???"]
    else:
        pool = [{"a": 1}, "???"]
    return st.sampled_from(pool)


def component_choice(kind: str) -> st.SearchStrategy[str]:
    names = registry(kind).names()
    others = [n for k in NODE_KINDS.values() if k != kind for n in registry(k).names()]
    right = st.sampled_from(names)  # three times as likely as a wrong one
    return st.one_of(
        right, right, right, st.sampled_from(others), st.sampled_from(NAMES_NOT_REGISTERED)
    )


@st.composite
def refused_edit(draw: st.DrawFn, base: Base) -> str:
    """One command-line override that composing must refuse."""
    typed = [k for k, v in base.leaves.items() if v is not None and tail(k) != "description"]
    kind = draw(st.sampled_from(("wrong_type", "unknown_key", "unknown_name", "section")))
    if kind == "wrong_type":
        key = draw(st.sampled_from(sorted(typed)))
        return override(key, draw(wrong_typed(base.leaves[key])))
    if kind == "unknown_key":
        node = draw(st.sampled_from(sorted(base.nodes)))
        return override(
            f"{node}.{draw(st.sampled_from(('bogus', 'hiden', 'Name', '_target_')))}", 1
        )
    if kind == "unknown_name":
        node = draw(st.sampled_from(sorted(base.nodes)))
        return override(f"{node}.name", draw(st.sampled_from(NAMES_NOT_REGISTERED)))
    return override(f"{draw(st.sampled_from(SECTIONS_EXTRA))}.x", 1)


@st.composite
def any_edit(draw: st.DrawFn, base: Base) -> tuple[str, tuple[str, str, Any] | str]:
    """One edit of any sort: ("file", (op, key, value)) or ("cli", "key=value")."""
    kind = draw(
        st.sampled_from(
            ("value",) * 4
            + ("component",) * 3
            + ("wrong", "node", "extra", "missing", "delete", "name")
        )
    )
    leaf_keys = sorted(k for k in base.leaves if tail(k) != "description")
    if kind in ("value", "wrong"):
        key = draw(st.sampled_from(leaf_keys))
        current = base.leaves[key]
        value = draw(valid_typed(key, current) if kind == "value" else wrong_typed(current))
        return "cli", override(key, value)
    if kind == "component":
        node = draw(st.sampled_from(sorted(base.nodes)))
        name = draw(component_choice(base.nodes[node]))
        # the whole node replaced, its old arguments dropped (not the data node: its defaults
        # are the full dataset, minutes to prepare)
        if base.nodes[node] != "datamodule" and draw(st.booleans()):
            return "cli", override(node, {"name": name})
        return "file", ("set", f"{node}.name", name)
    if kind == "node":  # a node replaced by something that is no node
        node = draw(st.sampled_from(sorted(base.nodes)))
        return "cli", override(node, draw(st.sampled_from([None, "resmlp", [1], 3, {}])))
    if kind == "extra":
        where = draw(st.sampled_from(sorted(base.nodes) + ["", "trainer"]))
        key = draw(st.sampled_from(("bogus", "x", "hidden", "lr")))
        value = draw(st.sampled_from(WRONG))
        return "file", ("set", f"{where}.{key}" if where else key, value)
    if kind == "missing":
        key = draw(st.sampled_from(leaf_keys))
        return "cli", override(key, draw(st.sampled_from(["???", None])))
    if kind == "delete":
        keys = sorted(k for k in own_keys(base.layer) if k != "name")
        return "file", ("delete", draw(st.sampled_from(keys)), None)
    bad_names = ("../escape", "/tmp/zoo-fuzz-abs", "", ".", "a/b", 3, [1], "ok_name")
    return "file", ("set", "name", draw(st.sampled_from(bad_names)))


@st.composite
def refused_cases(draw: st.DrawFn) -> Case:
    base = draw(st.sampled_from(RECIPES))
    return Case(base, overrides=[draw(refused_edit(load_base(base)))])


@st.composite
def any_cases(draw: st.DrawFn) -> Case:
    rel = draw(st.sampled_from(RECIPES))
    base = load_base(rel)
    case = Case(rel)
    for where, edit in draw(st.lists(any_edit(base), min_size=1, max_size=2)):
        if where == "file":
            case.file_edits.append(edit)
        else:
            case.overrides.append(edit)
    return case


# -- running an example ---------------------------------------------------------------------------


class Hang(BaseException):
    """An example ran past its time limit (a BaseException, so no handler swallows it)."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def expire(signum: int, frame: Any) -> None:
        raise Hang(f"no result within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextmanager
def memory_limit(gib: int) -> Iterator[None]:
    """Cap the address space, so that a size that slipped through fails to allocate instead of
    starving the machine (a tiny fit needs about 1 GiB)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = gib << 30 if hard == resource.RLIM_INFINITY else min(gib << 30, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def full_size_data(recipe_file: Path, argv: list[str]) -> bool:
    """Whether an edit cut a stage's data loose from the tiny overrides (a replaced ``data``
    node no longer links to the stage that the overrides reach), so that the example would
    prepare and train at full size: minutes, not a hang, and not what fuzzing looks for."""
    try:
        recipe = load_recipe(recipe_file, argv[2:])
    except Exception:  # noqa: BLE001 -- a recipe that does not load trains nothing
        return False
    stages, sizes = [recipe], []
    while stages:
        stage = stages.pop()
        stages.extend(stage.requires.values())
        data = stage.cfg.get("data")
        if isinstance(data, Mapping) and data.get("meshes") is None:
            sizes.append(data.get("n_shapes", 2000))
    return any(not isinstance(n, int) or n > 64 for n in sizes)


def half_written(home: Path) -> list[Path]:
    """Run folders with neither ``metrics.json`` nor a checkpoint."""
    return [
        run
        for run in (home / "runs").glob("*/*")
        if run.is_dir()
        and not (run / "metrics.json").is_file()
        and not any((run / "checkpoints").glob("*.ckpt"))
    ]


def run_case(
    case: Case,
    workdir: Path,
    capsys: pytest.CaptureFixture[str],
    limit: float,
    refused: bool = False,
) -> str:
    """Fit ``case`` through the command line and check the outcome (see the module's doc);
    ``refused``: the case is bad input that composing must refuse (status 2)."""
    example = Path(tempfile.mkdtemp(dir=workdir))
    recipe_file = example / "fuzzed.yaml"
    recipe_file.write_text(case.recipe_text())
    home = example / "zoo-home"
    argv = case.argv(recipe_file)
    shown = f"{case}\nzoo {' '.join(argv)}\n--- {recipe_file.name}\n{recipe_file.read_text()}"
    if not refused and currently_in_test_context():
        assume(not full_size_data(recipe_file, argv))
    capsys.readouterr()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ZOO_HOME", str(home))
        try:
            with time_limit(limit), memory_limit(8):
                code = main(argv)
        except Hang as hang:
            raise Hang(f"{hang}\n{shown}") from None
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    if currently_in_test_context():
        event(f"exit status {code}")  # --hypothesis-show-statistics counts them
    assert code in (0, 1, 2), f"exit status {code}\n{shown}\n{err}"
    if refused:
        assert code == 2, f"bad input, but exit status {code}\n{shown}\n{err}"
    assert "Traceback" not in err, f"a traceback\n{shown}\n{err}"
    if code == 0:
        finished = list((home / "runs").glob("*/*/metrics.json"))
        assert finished, f"status 0 but no finished run\n{shown}\n{err}"
        return ""
    assert lines and lines[-1].startswith("zoo: error:"), f"no one-line error\n{shown}\n{err}"
    leftovers = half_written(home)
    assert not leftovers, f"half-written run folders {leftovers}\n{lines[-1]}\n{shown}"
    return lines[-1]


@pytest.fixture
def fresh_zoo_log_handler():
    """`zoo.cli.main` binds its log handler to the stderr of the first test that calls it;
    give this test its own so that capsys sees (and clears) the messages."""
    logger = logging.getLogger("zoo")
    saved = logger.handlers[:]
    logger.handlers.clear()
    yield
    logger.handlers[:] = saved


FUZZ = settings(
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
    ],
)


@settings(FUZZ, max_examples=15)
@given(case=refused_cases())
def test_recipes_composing_refuses_fail_with_one_line(
    case, tmp_path, capsys, fresh_zoo_log_handler
):
    run_case(case, tmp_path, capsys, limit=60, refused=True)


@pytest.mark.slow
@settings(FUZZ, max_examples=200)
@given(case=any_cases())
def test_fuzzed_recipes_train_a_step_or_fail_with_one_line(
    case, tmp_path, capsys, fresh_zoo_log_handler
):
    run_case(case, tmp_path, capsys, limit=600)  # a hang never returns; a busy machine is slow


VAE, FLOW = RECIPES[0], RECIPES[3]

# What fuzzing found, each once an exit with status 1 (an exception's one line, no place in the
# recipe) or a run written where it should not be; now refused while composing, saying where.
FOUND = [
    (Case(FLOW, overrides=["task.conditioner.name=[]"]), "task.conditioner.name: expected the"),
    (Case(VAE, overrides=["task.vae.hidden=-1"]), "task.vae (vae/occupancy): latent_dim and"),
    (
        Case(FLOW, overrides=["task.objective={name: regression, foo: 1}"]),
        "task.objective.foo: unknown key for objective/regression",
    ),
    (Case(VAE, overrides=["trainer.accelerator=null"]), "trainer.accelerator: expected str |"),
    (Case(VAE, overrides=["trainer.accelerator=[1, 2]"]), "expected str | Accelerator"),
    (Case(VAE, overrides=["trainer.precision=abc"]), "expected 64 | 32 | 16 |"),
    (Case(VAE, [("set", "name", "../escape")]), "name must be one folder name"),
    (Case(VAE, [("set", "name", "/tmp/zoo-fuzz-abs")]), "name must be one folder name"),
    (Case(VAE, overrides=["name=[1]"]), "name must be one folder name"),
    (Case(VAE, overrides=["seed=4294967296"]), "seed must be at most 4294967295"),
    (Case(VAE, overrides=["task.kl_weight=???"]), "task.kl_weight is missing (???)"),
    (Case(VAE, overrides=["task.lr=${oc.env:HOME}"]), "resolver 'oc.env'"),
]


@pytest.mark.parametrize("case, message", FOUND, ids=[m for _, m in FOUND])
def test_what_fuzzing_found_is_refused_with_its_place(
    case, message, tmp_path, capsys, fresh_zoo_log_handler
):
    assert message in run_case(case, tmp_path, capsys, limit=60, refused=True)
