"""Recipes: YAML files that compose registered components into an experiment.

A recipe is read by OmegaConf. Its top-level sections are::

    name: vae_occupancy          # the run folder's name (default: the file's stem)
    base: [recipes/other.yaml]   # recipes this one extends, merged in order, this file last
    requires: {vae: recipes/vae_occupancy.yaml}   # stages fitted (or reused) before this one
    cascade: {stages: 3}         # this recipe is the last of a chain of stages (below)
    seed: 0
    data: {name: grasps, ...}    # a datamodule node
    task: {name: vae, ...}       # a task node (a LightningModule) with its model nodes inside
    trainer: {max_steps: ...}    # arguments of lightning.Trainer
    logger: wandb                # wandb | csv | none
    checkpoint_every: 100        # training steps between resumable checkpoints (0: epoch ends)
    nonfinite_loss: stop         # stop | skip: what a NaN or infinite training loss does

Dotted overrides from the command line (``task.vae.hidden=64``, ``requires.vae.seed=1``) are
applied after ``base`` and ``requires`` are expanded, so they reach required stages too. A
``seed=N`` override reaches every required stage that is not given a seed of its own, so a
seed varies the whole pipeline (initialisation, training order, sampling noise; the data have
``data.seed``). Values
that must agree are linked by interpolation (``vae: ${requires.vae.task.vae}``)
and resolved before anything is built. Nothing in a recipe runs code: components are registered
names, and interpolations are links (``${path}``) or one of :data:`ALLOWED_RESOLVERS`; any other
resolver (``oc.env``, ``oc.decode``, one another library registered) is refused before anything
resolves.

A ``cascade: {stages: N}`` section makes the recipe a chain of N stages of itself: stage ``i``
is the recipe with ``cascade.stage = i`` (link it where it matters: ``task: {cascade_stage:
${cascade.stage}}``), named ``<name>_stage<i>``, and stage ``i > 1`` requires stage ``i - 1``
as ``requires.previous``. The recipe loaded is stage N; fitting it fits the others first.
``cascade.stages`` is in no hash, so stage ``i`` of a chain of 5 is stage ``i`` of a chain of
3, reused. Overrides (``cascade.stages=5``, ``trainer.max_steps=10``) apply to every stage.

Each artifact is keyed by the hash of the part of the recipe that determines it
(:func:`artifact_hash`): settings that do not change results (logger, devices, progress bars)
are left out.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import GrammarParseError, MissingMandatoryValue, OmegaConfBaseException
from omegaconf.grammar.gen.OmegaConfGrammarParser import OmegaConfGrammarParser
from omegaconf.grammar_parser import parse as parse_interpolation

from zoo.errors import RecipeError

SECTIONS = (
    "name",
    "description",
    "base",
    "requires",
    "cascade",
    "seed",
    "data",
    "task",
    "trainer",
    "logger",
    "eval",
    "checkpoint_every",
    "nonfinite_loss",
)
#: the top-level sections that hold a component node, and the kind of that node
COMPONENT_SECTIONS = {"data": "datamodule", "task": "task"}
LOGGERS = ("wandb", "csv", "none")
#: the OmegaConf resolvers a recipe may call; plain links ``${path.to.key}`` are always allowed
ALLOWED_RESOLVERS = ("oc.select", "oc.dict.keys", "oc.dict.values")
MAX_SEED = 2**32 - 1  # numpy's and Lightning's bound
#: what a training step with a NaN or infinite loss does: stop the run, or skip the batch
NONFINITE_LOSS = ("stop", "skip")

# Settings that change how a run is carried out, not what it produces: left out of every hash.
NON_DETERMINING = {
    "name": None,
    "description": None,
    "logger": None,
    "checkpoint_every": None,
    "cascade": ("stages",),
    "data": ("num_workers", "prepare_workers"),
    "trainer": (
        "accelerator",
        "devices",
        "strategy",
        "num_nodes",
        "enable_progress_bar",
        "enable_model_summary",
        "log_every_n_steps",
    ),
}


@dataclass
class Recipe:
    """A composed, fully resolved recipe.

    Attributes:
        cfg: the resolved recipe as plain dicts and lists; ``requires`` holds the required
            stages' recipes in full.
        path: the file it was read from (``None`` when rebuilt from a checkpoint).
        requires: the required stages as :class:`Recipe` objects, by stage name.
    """

    cfg: dict[str, Any]
    path: Path | None = None
    requires: dict[str, Recipe] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.cfg["name"])

    @property
    def task_name(self) -> str:
        return str(self.cfg["task"]["name"])

    @property
    def hash(self) -> str:
        """The run's id: the hash of everything that determines this stage's results."""
        return artifact_hash(self.cfg)

    @property
    def logger(self) -> str:
        return str(self.cfg.get("logger", "csv"))

    @property
    def seed(self) -> int:
        """The seed of model initialisation, training order and noise, and evaluation."""
        return int(self.cfg.get("seed", 0))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.cfg, sort_keys=False)

    @classmethod
    def from_yaml(cls, text: str) -> Recipe:
        """Rebuild a resolved recipe (as saved in a run folder or a checkpoint)."""
        try:
            cfg = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise RecipeError(
                f"saved recipe is malformed YAML: {str(exc).splitlines()[0]}"
            ) from exc
        if not isinstance(cfg, dict):
            raise RecipeError("saved recipe is not a mapping")
        return cls(cfg, None, {k: cls(v) for k, v in (cfg.get("requires") or {}).items()})


def load_recipe(
    path: str | Path,
    overrides: Sequence[str] = (),
    shared: Mapping[str, Recipe] | None = None,
    _chain: tuple[Path, ...] = (),
) -> Recipe:
    """Read, compose and resolve the recipe at ``path`` with dotted ``overrides``.

    Each required stage is loaded as a recipe of its own (its interpolations resolve in its own
    file's scope) with the overrides under ``requires.<stage>.``. Stages are shared by name: a
    required recipe's own ``requires.vae`` is replaced by this recipe's ``vae`` when both name
    one, so a pipeline has one VAE (``shared`` carries them down).

    Raises:
        RecipeError: a missing file, malformed YAML, an unknown section, a bad override or an
            interpolation that does not resolve; the message says what to change.
    """
    file = find_recipe_file(Path(path), _chain[-1].parent if _chain else Path.cwd()).resolve()
    if file in _chain:
        raise RecipeError("required stages loop: " + " -> ".join(str(p) for p in (*_chain, file)))
    node = _compose(file, file.parent, chain=())
    own, per_stage = _split_overrides(_follow_links_in_order(node, overrides))
    stages = _cascade_length(node, own, file)
    if stages is None:
        return _load_stage(file, Path(path), node, own, per_stage, shared, _chain)
    if CASCADE_PREVIOUS in per_stage:
        raise RecipeError(
            f"override of requires.{CASCADE_PREVIOUS}: in a cascade every stage gets the same "
            "overrides; write them without the requires.previous. prefix"
        )
    own = [item for item in own if not item.startswith("cascade.")]
    previous: Recipe | None = None
    for stage in range(1, stages + 1):
        staged = copy.deepcopy(node)
        staged.cascade = {"stages": stages, "stage": stage}
        staged.name = f"{node.name}_stage{stage}"
        loaded = _load_stage(file, Path(path), staged, own, per_stage, shared, _chain, previous)
        if previous is not None and _unstaged(loaded.cfg) == _unstaged(previous.cfg):
            raise RecipeError(
                f"{file}: cascade.stage is linked nowhere, so its stages are all alike; link it "
                "where the stage's index matters (task: {cascade_stage: ${cascade.stage}})"
            )
        previous = loaded
    assert previous is not None
    return previous


def _unstaged(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A stage's resolved recipe without what every stage of a cascade has of its own."""
    return {k: v for k, v in cfg.items() if k not in ("name", "cascade", "requires")}


#: the stage name under which a cascade's stage requires the one before it
CASCADE_PREVIOUS = "previous"
#: the most stages a cascade may have (a guard against a typo such as 300)
MAX_CASCADE = 32


def _cascade_length(node: DictConfig, own: Sequence[str], file: Path) -> int | None:
    """N of a ``cascade: {stages: N}`` section (after this recipe's ``cascade.`` overrides), or
    ``None`` when the recipe is no cascade."""
    cascade = node.get("cascade")
    overridden = [item for item in own if item.startswith("cascade.")]
    if cascade is None and not overridden:
        return None
    probe = _apply_overrides(OmegaConf.create({"cascade": cascade or {}}), overridden)
    section = OmegaConf.to_container(probe.cascade, resolve=False)
    if not isinstance(section, dict) or set(section) - {"stages"}:
        raise RecipeError(
            f"{file}: `cascade:` takes one key, stages: N (cascade.stage is set by zoo)"
        )
    stages = section.get("stages")
    if not isinstance(stages, int) or isinstance(stages, bool) or not 1 <= stages <= MAX_CASCADE:
        raise RecipeError(
            f"{file}: cascade.stages must be an integer from 1 to {MAX_CASCADE}, got {stages!r}"
        )
    return stages


def _load_stage(
    file: Path,
    path: Path,
    node: DictConfig,
    own: Sequence[str],
    per_stage: Mapping[str, list[str]],
    shared: Mapping[str, Recipe] | None,
    _chain: tuple[Path, ...],
    previous: Recipe | None = None,
) -> Recipe:
    """The rest of :func:`load_recipe` for one composed node: its required stages (and a
    cascade's ``previous`` one), its own overrides, resolution and checks."""
    requires: dict[str, Recipe] = {}
    refs = node.pop("requires", None) or {}
    if not isinstance(refs, (DictConfig, dict)):
        raise RecipeError(f"{file}: `requires:` maps stage names to recipe paths")
    for stage, ref in refs.items():
        if shared and stage in shared:
            if stage in per_stage:
                raise RecipeError(
                    f"{file}: its stage {stage!r} is shared with the recipe that requires it; "
                    f"override that one's requires.{stage}.<key> instead"
                )
            requires[stage] = shared[stage]
            continue
        ref, pinned = _stage_reference(ref, f"{file}: requires.{stage}")
        sub_shared = {**(shared or {}), **requires}
        requires[stage] = load_recipe(
            find_recipe_file(Path(ref), file.parent),
            _with_seed([*pinned, *per_stage.get(stage, [])], own),
            sub_shared,
            (*_chain, file),
        )
    if previous is not None:
        if CASCADE_PREVIOUS in requires:
            raise RecipeError(
                f"{file}: a cascade's stage requires the one before it as "
                f"requires.{CASCADE_PREVIOUS}; name the recipe's own stage otherwise"
            )
        requires[CASCADE_PREVIOUS] = previous
    unknown = sorted(set(per_stage) - set(requires))
    if unknown:
        raise RecipeError(
            f"override of requires.{unknown[0]}: {file} requires no stage {unknown[0]!r}"
        )
    if requires:
        node.requires = {stage: _literal(sub.cfg) for stage, sub in requires.items()}
    node = _apply_overrides(node, own)
    check_resolvers(OmegaConf.to_container(node, resolve=False), str(file))
    try:
        cfg = OmegaConf.to_container(node, resolve=True, throw_on_missing=True)
    except MissingMandatoryValue as exc:
        key = getattr(exc, "full_key", None) or "a value"
        raise RecipeError(
            f"{file}: {key} is missing (???); set it in the recipe or with {key}=VALUE"
        ) from exc
    except OmegaConfBaseException as exc:
        raise RecipeError(f"{file}: {_omegaconf_message(exc)}") from exc
    assert isinstance(cfg, dict)
    _check_sections(cfg, file)
    return Recipe(cfg, path, requires)


def _stage_reference(ref: Any, where: str) -> tuple[str, list[str]]:
    """A ``requires:`` entry: a recipe path, or ``{recipe: PATH, seed: N}``, a stage whose seed
    is its own (a measuring instrument, such as the features an FID is computed in, that the
    compared runs must share): the path and the overrides it adds (``["seed=N"]``)."""
    if isinstance(ref, str):
        return ref, []
    if isinstance(ref, (DictConfig, dict)) and set(ref) == {"recipe", "seed"}:
        path, seed = ref["recipe"], ref["seed"]
        if isinstance(path, str) and isinstance(seed, int) and not isinstance(seed, bool):
            return path, [f"seed={seed}"]
    raise RecipeError(
        f"{where} must be the path of a recipe file, or {{recipe: PATH, seed: N}} for a stage "
        "whose seed stays fixed whatever this recipe's seed"
    )


def _with_seed(stage_overrides: Sequence[str], own: Sequence[str]) -> list[str]:
    """A required stage's overrides with this recipe's ``seed=`` override added, unless the
    stage has its own (``requires.vae.seed=3``): a seed varies every stage it needs, each
    fitted (or reused, by hash) once per seed, the data staying fixed."""
    seeds = [item for item in own if item.partition("=")[0] == "seed"]
    if not seeds or any(item.partition("=")[0] == "seed" for item in stage_overrides):
        return list(stage_overrides)
    return [*stage_overrides, seeds[-1]]


_LINK = re.compile(r"\$\{([A-Za-z_][\w.]*)\}")


def _follow_links_in_order(node: DictConfig, overrides: Sequence[str]) -> list[str]:
    """:func:`_follow_links` of each override in turn: an override that replaced a link
    (``data={name: grasps}`` where ``data`` was one) is the node that later overrides under it
    (``data.n_shapes=8``) change, not the link's old target."""
    replaced: list[list[str]] = []
    out = []
    for item in overrides:
        key = item.partition("=")[0].split(".")
        out.append(_follow_links(node, item, replaced))
        if _link_target(node, key) is not None:
            replaced.append(key)
    return out


def _follow_links(node: DictConfig, item: str, replaced: Sequence[list[str]] = ()) -> str:
    """Rewrite an override whose key passes through a link to the link's target.

    ``data.n_shapes=8`` where ``data: ${requires.vae.data}`` becomes
    ``requires.vae.data.n_shapes=8``: a link says two values are one, so an override changes
    both, in the stage that owns the value. Only links above the named key are followed: an
    override whose key is itself a link (``trainer.val_check_interval=1.0`` where
    ``val_check_interval: ${trainer.max_steps}``) replaces that link.
    """
    key, sep, value = item.partition("=")
    parts = key.split(".")
    for _ in range(16):  # links of links, but never a loop
        if parts[0] == "requires":
            break  # required stages are loaded on their own, with their overrides
        target, depth = _first_link(node, parts, replaced)
        if target is None:
            break
        parts = target.split(".") + parts[depth:]
    else:
        raise RecipeError(f"override {item!r}: its key runs through a loop of links")
    return ".".join(parts) + sep + value


def _first_link(
    node: DictConfig, parts: list[str], replaced: Sequence[list[str]]
) -> tuple[str | None, int]:
    """The target and depth of the first link above the key ``parts`` (the key itself is
    not followed), or ``(None, 0)``; a link that an earlier override replaced stops the walk."""
    for depth in range(1, len(parts)):
        if parts[:depth] in replaced:
            return None, 0
        target = _link_target(node, parts[:depth])
        if target is not None:
            return target, depth
    return None, 0


def _link_target(node: DictConfig, parts: list[str]) -> str | None:
    """The absolute path that the node at ``parts`` links to, if it is a plain ``${path}``."""
    parent: Any = node
    for part in parts[:-1]:
        if not isinstance(parent, DictConfig) or part not in parent:
            return None
        child = parent._get_node(part)
        if child is None or child._is_interpolation():
            return None
        parent = parent[part]
    if not isinstance(parent, DictConfig) or parts[-1] not in parent:
        return None
    leaf = parent._get_node(parts[-1])
    if leaf is None or not leaf._is_interpolation():
        return None
    match = _LINK.fullmatch(str(leaf._value()))
    return match.group(1) if match else None


def _split_overrides(overrides: Sequence[str]) -> tuple[list[str], dict[str, list[str]]]:
    """This recipe's overrides, and those under ``requires.<stage>.`` by stage (prefix removed)."""
    own: list[str] = []
    per_stage: dict[str, list[str]] = {}
    for item in overrides:
        key = item.partition("=")[0]
        parts = key.split(".")
        if parts[0] == "requires":
            if len(parts) < 3:
                raise RecipeError(f"override {item!r}: use requires.<stage>.<key>=value")
            per_stage.setdefault(parts[1], []).append(item[len(f"requires.{parts[1]}.") :])
        else:
            own.append(item)
    return own, per_stage


def _check_sections(cfg: Mapping[str, Any], path: Path | None) -> None:
    where = str(path) if path else f"recipe {cfg.get('name', '?')}"
    for key in cfg:
        if key not in SECTIONS:
            close = difflib.get_close_matches(str(key), SECTIONS, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise RecipeError(
                f"{where}: unknown section {key!r}; {hint}sections: {', '.join(SECTIONS)}"
            )
    _check_name(cfg.get("name"), where)
    for section in COMPONENT_SECTIONS:
        if not isinstance(cfg.get(section), Mapping):
            raise RecipeError(f"{where}: needs a `{section}:` node with a `name:`")
    logger = cfg.get("logger", "csv")
    if logger not in LOGGERS:
        raise RecipeError(f"{where}: logger must be one of {', '.join(LOGGERS)}, got {logger!r}")
    if not isinstance(cfg.get("trainer", {}), Mapping):
        raise RecipeError(f"{where}: `trainer:` must be a mapping of lightning.Trainer arguments")
    for key, default in (("seed", 0), ("checkpoint_every", 100)):
        value = cfg.get(key, default)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise RecipeError(f"{where}: {key} must be a non-negative integer, got {value!r}")
    if cfg.get("seed", 0) > MAX_SEED:
        raise RecipeError(f"{where}: seed must be at most {MAX_SEED}, got {cfg['seed']!r}")
    if cfg.get("nonfinite_loss", "stop") not in NONFINITE_LOSS:
        raise RecipeError(
            f"{where}: nonfinite_loss must be one of {', '.join(NONFINITE_LOSS)}, "
            f"got {cfg['nonfinite_loss']!r}"
        )


def _check_name(name: Any, where: str) -> None:
    """A recipe's name is one folder name: its runs live in ``$ZOO_HOME/runs/<name>/``."""
    if (
        not isinstance(name, str)
        or name.strip() in ("", ".", "..")
        or any(c in name for c in "/\\\0")
    ):
        raise RecipeError(
            f"{where}: name must be one folder name (no '/', not '.' or '..'), got {name!r}; "
            "it names the run folder $ZOO_HOME/runs/<name>/"
        )


def find_recipe_file(ref: str | Path, base_dir: Path) -> Path:
    """Resolve a recipe reference: relative to ``base_dir`` (the including file's folder, or the
    working directory for the recipe named on the command line), then to the working
    directory, then to each folder above ``base_dir`` (so ``recipes/x.yaml`` works from inside
    ``recipes/paper/``)."""
    ref = Path(ref)
    if ref.is_absolute():
        candidates = [ref]
    else:
        candidates = [
            base_dir / ref,
            Path.cwd() / ref,
            *(parent / ref for parent in base_dir.parents),
        ]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise RecipeError(
        f"recipe file not found: {ref} (looked in {base_dir}, the working directory and above)"
    )


def read_yaml(path: Path) -> DictConfig:
    try:
        node = OmegaConf.load(path)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise RecipeError(f"{path}: malformed YAML{where}: {problem}") from exc
    except OmegaConfBaseException as exc:
        raise RecipeError(f"{path}: {_omegaconf_message(exc)}") from exc
    except OSError as exc:
        raise RecipeError(f"cannot read recipe {path}: {exc.strerror}") from exc
    if not isinstance(node, DictConfig):
        raise RecipeError(f"{path}: a recipe must be a YAML mapping, got a list")
    check_resolvers(OmegaConf.to_container(node, resolve=False), str(path))
    return node


def _compose(ref: Path, base_dir: Path, chain: tuple[Path, ...]) -> DictConfig:
    path = find_recipe_file(ref, base_dir).resolve()
    if path in chain:
        cycle = " -> ".join(str(p) for p in (*chain, path))
        raise RecipeError(f"recipe inheritance loops: {cycle}")
    node = read_yaml(path)
    own_name = node.get("name")
    bases = node.pop("base", None) or []
    if isinstance(bases, str):
        bases = [bases]
    if not isinstance(bases, (list, ListConfig)):
        raise RecipeError(f"{path}: `base:` must be a recipe path or a list of them")
    merged = [_compose(Path(str(b)), path.parent, (*chain, path)) for b in bases]
    for base in merged:
        _drop_replaced(base, node)
    node = OmegaConf.merge(*merged, node) if merged else node
    node.name = own_name or path.stem  # a base's name never names the recipe built on it
    return node


def _drop_replaced(base: DictConfig, child: DictConfig) -> None:
    """Remove from ``base`` the component nodes that ``child`` replaces: a node that names
    another component (``denoiser: {name: dit}`` over ``{name: resmlp, blocks: 4}``) replaces
    the inherited node whole, since the old component's arguments are not the new one's."""
    for key in list(child.keys()):
        if key not in base:
            continue
        b, c = base._get_node(key), child._get_node(key)
        if b is None or c is None or b._is_interpolation() or c._is_interpolation():
            continue
        if not isinstance(base[key], DictConfig) or not isinstance(child[key], DictConfig):
            continue
        if "name" in child[key] and "name" in base[key] and child[key].name != base[key].name:
            del base[key]
        else:
            _drop_replaced(base[key], child[key])


def _apply_overrides(node: DictConfig, overrides: Sequence[str]) -> DictConfig:
    """Apply this recipe's dotted overrides (those of required stages went to their loads)."""
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise RecipeError(f"override {item!r} must look like section.key=value")
        if key.split(".")[0] not in SECTIONS:
            close = difflib.get_close_matches(key.split(".")[0], SECTIONS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise RecipeError(f"override {item!r}: unknown section {key.split('.')[0]!r}{hint}")
        parsed = parse_value(value)
        check_resolvers(parsed, f"override {item!r}", key)
        try:
            OmegaConf.update(node, key, parsed, merge=False, force_add=True)
        except OmegaConfBaseException as exc:
            raise RecipeError(f"override {item!r}: {_omegaconf_message(exc)}") from exc
    return node


def parse_value(text: str) -> Any:
    """A command-line value read as YAML by OmegaConf (so ``1e-4`` is a float), else the text.

    Nothing resolves here: an interpolation stays a string (``${task.lr}``), and mappings and
    lists come back as plain ``dict`` and ``list``.
    """
    if text == "":
        return ""
    try:
        return OmegaConf.to_container(OmegaConf.create(f"v: {text}"), resolve=False)["v"]
    except (yaml.YAMLError, OmegaConfBaseException):
        return text


# -- interpolations --------------------------------------------------------------------------------


def check_resolvers(value: Any, where: str, key: str = "") -> None:
    """Refuse every resolver call in ``value`` (plain data: dicts, lists, strings) other than
    :data:`ALLOWED_RESOLVERS`, before anything resolves; links ``${path}`` pass.

    Nested calls (``${oc.select:a,${oc.env:X}}``) and calls inside text (``"a_${oc.env:X}"``)
    are found too.

    Raises:
        RecipeError: naming ``where`` (the file or the override), the key and the resolver.
    """
    if isinstance(value, Mapping):
        for k, v in value.items():
            check_resolvers(v, where, f"{key}.{k}" if key else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            check_resolvers(v, where, f"{key}[{i}]")
    elif isinstance(value, str) and "${" in value:
        for name in _resolver_names(value, where, key):
            if name not in ALLOWED_RESOLVERS:
                raise RecipeError(_refusal(name, value, where, key))


def _resolver_names(text: str, where: str, key: str) -> list[str]:
    """The names of the resolvers that ``text`` calls, nested ones included; a name that is
    itself an interpolation comes back as its text (``${x}``), which no allow-list holds."""
    try:
        tree = parse_interpolation(text)
    except GrammarParseError as exc:
        first = str(exc).strip().splitlines()[0]
        raise RecipeError(
            f"{where}: {key or 'value'}: malformed interpolation {text!r} ({first}); "
            "a link is written ${path.to.key}, a literal ${ as \\${"
        ) from None
    names: list[str] = []
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, OmegaConfGrammarParser.InterpolationResolverContext):
            names.append(node.resolverName().getText())
        stack.extend(getattr(node, "children", None) or [])
    return names


def _refusal(name: str, text: str, where: str, key: str) -> str:
    if name == "oc.env":
        instead = (
            "write the value itself, or give it on the command line (key=value); environment "
            "variables would be saved with the run"
        )
    else:
        instead = "write the value itself, or link the key that holds it with ${path.to.key}"
    return (
        f"{where}: {key or 'value'}: resolver {name!r} in {text!r} is not allowed in a recipe; "
        f"{instead} (allowed: links and {', '.join(ALLOWED_RESOLVERS)})"
    )


def _literal(obj: Any) -> Any:
    """``obj`` (resolved plain data) with every ``${`` escaped, so that OmegaConf reads its
    strings back as the same text instead of interpolating them again."""
    if isinstance(obj, Mapping):
        return {k: _literal(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_literal(v) for v in obj]
    if isinstance(obj, str) and "${" in obj:
        return re.sub(r"(\\*)\$\{", lambda m: m.group(1) * 2 + "\\${", obj)
    return obj


def _omegaconf_message(exc: OmegaConfBaseException) -> str:
    msg = str(exc).splitlines()[0]
    key = getattr(exc, "full_key", None)
    return f"{key}: {msg}" if key else msg


# -- keys ----------------------------------------------------------------------------------------


def accepts_key(cfg: Mapping[str, Any], key: str) -> bool:
    """Whether the dotted ``key`` names an argument of the component whose node holds it.

    ``data.n_surface_samples`` is accepted when the ``data`` node's datamodule takes
    ``n_surface_samples``, whether or not the recipe writes it; nested component nodes
    (``task.vae.encoding.n_freqs``) are followed through their constructors' type hints, and
    ``requires.<stage>.`` into the stage's own recipe.
    """
    from zoo.registry import node_accepts

    parts = key.split(".")
    while parts[:1] == ["requires"] and len(parts) > 2:
        cfg = (cfg.get("requires") or {}).get(parts[1])
        if not isinstance(cfg, Mapping):
            return False
        parts = parts[2:]
    if len(parts) < 2 or parts[0] not in COMPONENT_SECTIONS:
        return False
    return node_accepts(COMPONENT_SECTIONS[parts[0]], cfg.get(parts[0]), parts[1:])


# -- hashes ---------------------------------------------------------------------------------------


def _strip(cfg: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(cfg))
    for section, keys in NON_DETERMINING.items():
        if keys is None:
            out.pop(section, None)
        elif isinstance(out.get(section), dict):
            for key in keys:
                out[section].pop(key, None)
    if isinstance(out.get("requires"), dict):
        out["requires"] = {k: artifact_hash(v) for k, v in out["requires"].items()}
    return out


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def artifact_hash(cfg: Mapping[str, Any]) -> str:
    """Hash of a stage's resolved recipe without the settings that do not change its results.

    A required stage enters through its own hash, so two recipes that require the same VAE
    share it.
    """
    return _digest(_strip(cfg))


_LOADER_KEYS = ("batch_size", "num_workers", "prepare_workers")


def data_hash(data_cfg: Mapping[str, Any]) -> str:
    """Hash of a data node without the settings that do not change the data (batch size,
    workers)."""
    return _digest({k: v for k, v in data_cfg.items() if k not in _LOADER_KEYS})
