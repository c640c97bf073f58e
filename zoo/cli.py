"""The ``zoo`` command line.

Exit status: 0 on success, 2 for usage errors (bad recipe, unknown name, missing file), 1 for
failures while running. Errors are one line; ``zoo --debug ...`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from zoo.errors import UsageError, ZooError

log = logging.getLogger("zoo")


def _recipe_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("recipe", help="recipe YAML file")
    p.add_argument("overrides", nargs="*", help="dotted overrides, e.g. task.vae.hidden=64")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="zoo", description="Generative models for robot perception, composed by YAML recipes."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("fit", help="fit a recipe (and the stages it requires)")
    _recipe_args(p)
    p.add_argument("--fresh", action="store_true", help="train again even if a finished run exists")

    p = sub.add_parser("show", help="print the resolved recipe and its hashes")
    _recipe_args(p)

    p = sub.add_parser(
        "prepare", help="prepare a recipe's dataset and picture a few shapes or episodes"
    )
    _recipe_args(p)
    p.add_argument(
        "--picture", type=Path, help="PNG to write (default: in the dataset's cache folder)"
    )

    p = sub.add_parser("show-data", help="picture shapes of a recipe's dataset with their grasps")
    _recipe_args(p)
    p.add_argument("--split", default="train", help="train, val or heldout")
    p.add_argument("--count", type=int, default=4, help="number of shapes")
    p.add_argument("--out", type=Path, default=Path("shapes.png"), help="PNG to write")

    p = sub.add_parser("eval", help="evaluate a checkpoint on the val and held-out splits")
    p.add_argument("checkpoint", type=Path, help="a zoo checkpoint (.ckpt)")
    p.add_argument(
        "settings",
        nargs="*",
        help="evaluation settings, e.g. task.sample_steps=5 or trainer.devices=1",
    )
    p.add_argument(
        "--json", type=Path, metavar="FILE", help="also write the metrics, as metrics.json's, here"
    )

    p = sub.add_parser("sweep", help="run a sweep: a grid of overrides over a base recipe")
    p.add_argument("sweep", type=Path, help="sweep YAML file (recipes/sweeps/)")
    p.add_argument("--dry-run", action="store_true", help="list the points and stop")
    p.add_argument("--fresh", action="store_true", help="train every point again")
    p.add_argument(
        "--point",
        type=int,
        action="append",
        help="run only this point (0-based, repeatable): one machine's share",
    )
    p.add_argument(
        "--wandb-config",
        type=Path,
        metavar="YAML",
        help="write a wandb sweep configuration whose agents run the points, and stop",
    )

    p = sub.add_parser("compare", help="tables and plots of runs, sweeps or a wandb group")
    p.add_argument("sources", nargs="*", help="run folders, sweep files or sweep names")
    p.add_argument("--group", help="add the runs of this wandb group (offline runs included)")
    p.add_argument("--split", action="append", help="only this split (repeatable)")
    p.add_argument(
        "--metric",
        action="append",
        help="only the metrics matching this pattern, e.g. 'mean_*' (repeatable)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("comparison"), help="path stem of the .md/.csv/.png"
    )

    p = sub.add_parser(
        "sample",
        help="a shape from one grasp (flow checkpoint), shapes of a class, a prompt or views "
        "(voxel_ldm checkpoint), a rollout (world_model checkpoint), or the tactile properties "
        "of a surface image (tactile_regression or gasf_gan checkpoint), the top-k grasps on a mesh "
        "(grasp_net checkpoint)",
    )
    p.add_argument(
        "checkpoint",
        type=Path,
        help="a flow, voxel_ldm, world_model, tactile_regression, gasf_gan or grasp_net "
        "checkpoint (.ckpt)",
    )
    source = p.add_mutually_exclusive_group()
    source.add_argument(
        "--grasp",
        type=Path,
        action="append",
        help="flow: grasp file (.json or .npz, docs/DATA.md); once per touch of the same shape "
        "for the estimate from their union",
    )
    source.add_argument(
        "--val-index",
        type=int,
        help="flow: use grasp 0 of this val shape; world_model: roll out this val rollout; "
        "tactile_regression, gasf_gan: estimate this val material",
    )
    source.add_argument(
        "--mesh", type=Path, help="grasp_net: a watertight mesh file to find the top-k grasps on"
    )
    source.add_argument(
        "--lerobot",
        type=Path,
        help="world_model: a local LeRobot dataset to roll out an episode of",
    )
    p.add_argument("--top-k", type=int, default=10, help="grasp_net: grasps kept (>= 1)")
    p.add_argument("--episode", type=int, help="world_model --lerobot: the episode_index")
    p.add_argument("--start", type=int, default=0, help="world_model --lerobot: the first step")
    p.add_argument(
        "--camera", help="world_model --lerobot: camera key (default: the model's data node's)"
    )
    p.add_argument(
        "--action", help="world_model --lerobot: action key (default: the model's data node's)"
    )
    p.add_argument(
        "--horizon", type=int, help="world_model: frames to roll out (default: the task's horizon)"
    )
    p.add_argument(
        "--zero-actions",
        action="store_true",
        help="world_model: zero the actions (does the model follow them?)",
    )
    p.add_argument(
        "--class", dest="class_name", help="voxel_ldm: the class to sample (default: unconditional)"
    )
    p.add_argument("--prompt", help='voxel_ldm (text): the prompt, e.g. "a tall narrow bottle"')
    p.add_argument(
        "--image",
        type=Path,
        action="append",
        default=[],
        help="voxel_ldm (image): a 64x64 view, an RGBA depth+normal PNG or a depth PNG; once "
        "per view the model reads; tactile_regression, gasf_gan: a photograph of a surface",
    )
    p.add_argument(
        "--guidance",
        type=float,
        help="voxel_ldm, world_model: guidance scale (default: the model's)",
    )
    p.add_argument("--seed", type=int, default=0, help="voxel_ldm: seed of the samples")
    p.add_argument(
        "--samples",
        type=int,
        default=8,
        help="flow: latents sampled and averaged; voxel_ldm: shapes",
    )
    p.add_argument("--resolution", type=int, default=64, help="voxels per side of the grid")
    p.add_argument("--steps", type=int, help="sampler steps (default: the model's)")
    p.add_argument("--format", default="ply", choices=["ply", "obj"], help="mesh file format")
    p.add_argument("--out", type=Path, default=Path("samples"), help="folder for the files")
    p.add_argument(
        "--dense",
        action="store_true",
        help="decode every voxel (default: coarse grid refined near the surface)",
    )

    p.add_argument(
        "--next-touch",
        action="store_true",
        help="flow: also name the touch the active policy would take next (<stem>_next_touch.json)",
    )

    p = sub.add_parser(
        "touches",
        help="flow: IoU and Chamfer after 1..T touches chosen by the active and the random "
        "policy, beside retrieval from the same contacts (table, plot, JSON)",
    )
    p.add_argument("checkpoint", type=Path, help="a flow checkpoint conditioned on contacts")
    p.add_argument(
        "settings", nargs="*", help="evaluation settings of the model, e.g. task.refine_steps=20"
    )
    p.add_argument("--touches", type=int, default=5, help="touches of each shape")
    p.add_argument("--samples", type=int, default=24, help="active: samples behind p")
    p.add_argument("--shapes", type=int, help="the first N shapes of each split (default: all)")
    p.add_argument("--split", action="append", help="val, heldout (repeatable; default: both)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first and the random touches")
    p.add_argument("--out", type=Path, default=Path("touches"), help="folder for the files")

    p = sub.add_parser("list", help="list registered components and plugins")
    p.add_argument("pattern", nargs="?", default="*", help='fnmatch pattern, e.g. "denoiser/*"')
    p.add_argument(
        "--kinds", action="store_true", help="list the kinds instead: zoo's and the plugins'"
    )

    sub.add_parser("runs", help="list runs under $ZOO_HOME")
    return parser


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is when a record is logged (a caller that swaps it,
    such as pytest's capture, gets the messages; a closed old stream is never written)."""

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not log.handlers:
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    try:
        return COMMANDS[args.command](args) or 0
    except ZooError as exc:
        if args.debug:
            raise
        print(f"zoo: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("zoo: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 -- one line unless --debug
        if args.debug:
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(
            f"zoo: error: {type(exc).__name__}: {message} (zoo --debug shows the traceback)",
            file=sys.stderr,
        )
        return 1


def _load(args: argparse.Namespace):
    from zoo.recipe import load_recipe

    return load_recipe(args.recipe, args.overrides)


def cmd_fit(args: argparse.Namespace) -> int:
    from zoo.runs import fit, is_primary_process

    result = fit(_load(args), fresh=args.fresh)
    if is_primary_process():  # the other processes of a multi-process run say nothing
        print(format_metrics(result.metrics))
    return 0


def _evaluation_settings(items: Sequence[str], sections: Sequence[str]) -> dict[str, dict]:
    """``section.key=value`` items (``task.sample_steps=5``) by section, each of ``sections``
    present; a malformed item or another section is a :class:`UsageError`."""
    from zoo.recipe import parse_value

    settings: dict[str, dict] = {section: {} for section in sections}
    for item in items:
        key, sep, value = item.partition("=")
        section, _, name = key.partition(".")
        if not sep or section not in settings or not name or "." in name:
            forms = " or ".join(f"{s}.<key>=<value>" for s in sections)
            raise UsageError(f"{item!r}: evaluation settings look like {forms}")
        settings[section][name] = parse_value(value)
    return settings


def cmd_eval(args: argparse.Namespace) -> int:
    from zoo.run_folder import write_json_atomic
    from zoo.runs import evaluate_checkpoint, is_primary_process

    settings = _evaluation_settings(args.settings, ("task", "trainer"))
    result = evaluate_checkpoint(args.checkpoint, settings["task"], settings["trainer"])
    if is_primary_process():
        print(format_metrics(result))
        if args.json:
            write_json_atomic(args.json, result)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from zoo.sweep import describe, load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    if args.dry_run:
        print(f"sweep {sweep.name}: {len(sweep.points)} points over {sweep.recipe_path}")
        print(describe(sweep.points))
        return 0
    if args.wandb_config:
        import yaml

        from zoo.sweep import wandb_sweep_config

        args.wandb_config.write_text(yaml.safe_dump(wandb_sweep_config(sweep), sort_keys=False))
        print(
            f"wrote {args.wandb_config}: `wandb sweep {args.wandb_config}`, then `wandb agent ID`"
        )
        return 0
    sweep = run_sweep(sweep, fresh=args.fresh, only=args.point)
    print(describe(sweep.points))
    print(f"state: {sweep.state_file}")
    return 1 if any(p.status == "failed" for p in sweep.points) else 0


def cmd_compare(args: argparse.Namespace) -> int:
    from zoo.compare import compare

    if not args.sources and not args.group:
        raise UsageError("give run folders, sweeps or --group NAME to compare")
    words = [*map(str, args.sources), *(["--group", args.group] if args.group else [])]
    words += [w for split in args.split or [] for w in ("--split", split)]
    words += [w for metric in args.metric or [] for w in ("--metric", repr(metric))]
    command = " ".join(["zoo compare", *words, "--out", str(args.out)])
    tables, paths = compare(args.sources, args.out, args.group, args.split, command, args.metric)
    for table in tables:
        print(table.markdown() + "\n")
    for path in paths:
        print(f"wrote {path}")
    return 0


def cmd_sample(args: argparse.Namespace) -> int:
    from zoo.checkpoint import load
    from zoo.tasks.voxels import VoxelLDMTask
    from zoo.tasks.world_model import WorldModelTask

    task = load(args.checkpoint)
    world_only = [args.lerobot, args.episode, args.camera, args.action, args.horizon]
    if isinstance(task, WorldModelTask):
        return _sample_world_model(task, args)
    if any(v is not None for v in world_only) or args.zero_actions:
        raise UsageError(
            "--lerobot, --episode, --camera, --action, --horizon and --zero-actions are for "
            "world_model checkpoints"
        )
    from zoo.tasks.pregrasps.grasp_net import GraspNetTask

    if isinstance(task, GraspNetTask):
        return _sample_grasps(task, args)
    if args.mesh is not None:
        raise UsageError("--mesh is for grasp_net checkpoints")
    from zoo.tasks.tactile import TactileEstimationTask

    if isinstance(task, TactileEstimationTask):
        return _sample_tactile(task, args)
    if isinstance(task, VoxelLDMTask):
        from zoo.voxel_sampling import sample_condition, sample_voxels_to_files

        if args.grasp is not None or args.val_index is not None:
            raise UsageError(
                "--grasp and --val-index are for flow checkpoints; use --class, --prompt or --image"
            )
        condition = sample_condition(
            task, args.checkpoint, args.class_name, args.prompt, args.image
        )
        for note in condition.notes:
            print(f"note: {note}")
        paths = sample_voxels_to_files(
            task, args.checkpoint, condition, args.guidance, args.samples, args.steps,
            args.out, args.format, args.seed,
        )  # fmt: skip
        for path in paths:
            print(f"wrote {path}")
        return 0
    if args.class_name or args.prompt or args.image or args.guidance is not None:
        raise UsageError("--class, --prompt, --image and --guidance are for voxel_ldm checkpoints")
    from zoo.sampling import sample_to_files

    paths = sample_to_files(
        args.checkpoint,
        args.grasp,
        args.val_index,
        args.out,
        args.samples,
        args.resolution,
        args.steps,
        args.format,
        dense=args.dense,
        next_touch=args.next_touch,
    )
    for path in paths:
        if path.name.endswith("_next_touch.json"):
            record = json.loads(path.read_text())
            approach = ", ".join(f"{v:+.2f}" for v in record["approach"])
            print(f"next touch: candidate {record['candidate']} of {record['candidates']}, "
                  f"approach ({approach}), p(1-p) {record['score']:.3f} "
                  f"(median {record['median_score']:.3f})")  # fmt: skip
        print(f"wrote {path}")
    return 0


def cmd_touches(args: argparse.Namespace) -> int:
    from zoo.checkpoint import load, recipe_datamodule
    from zoo.tasks.grasps import LatentFlowTask
    from zoo.touch_experiment import TouchExperiment, TouchSettings, write_touch_results

    task = load(args.checkpoint, _evaluation_settings(args.settings, ("task",))["task"])
    if not isinstance(task, LatentFlowTask):
        raise UsageError(
            f"{args.checkpoint} is a {task.stage} checkpoint; zoo touches needs a flow checkpoint"
        )
    data = recipe_datamodule(task)
    data.setup()
    touch_settings = TouchSettings(
        touches=args.touches, samples=args.samples, shapes=args.shapes,
        splits=tuple(args.split or ("val", "heldout")), seed=args.seed,
    )  # fmt: skip
    record = TouchExperiment(task, data, touch_settings).run()
    paths = write_touch_results(record, args.out)
    print(paths[2].read_text())
    for path in paths:
        print(f"wrote {path}")
    return 0


def _sample_grasps(task, args: argparse.Namespace) -> int:
    from zoo.grasp_sampling import grasps_to_files

    if args.mesh is None:
        raise UsageError("a grasp_net checkpoint ranks grasps on --mesh FILE")
    if args.top_k < 1:  # before anything is loaded or written
        raise UsageError(f"--top-k must be at least 1, got {args.top_k}")
    record, paths = grasps_to_files(task, args.mesh, args.top_k, args.out, args.seed)
    print(f"{'rank':>4} {'score':>7} {'force closure':>14} {'epsilon':>8}")
    for g in record["grasps"]:
        print(f"{g['rank']:>4} {g['score']:>7.3f} {str(g['success']):>14} {g['epsilon']:>8.4f}")
    for path in paths:
        print(f"wrote {path}")
    return 0


def _sample_tactile(task, args: argparse.Namespace) -> int:
    from zoo.tactile_sampling import estimate_to_files

    name = task.task_name
    if args.grasp is not None or args.class_name or args.prompt or args.guidance is not None:
        raise UsageError(f"a {name} checkpoint estimates --image FILE or --val-index N")
    if len(args.image) > 1:
        raise UsageError(f"a {name} checkpoint estimates one --image at a time")
    image = args.image[0] if args.image else None
    record, paths = estimate_to_files(task, image, args.val_index, args.out)
    columns = [c for c in ("estimate", "true") if c in record]
    print(f"{'property':<10}" + "".join(f"{c:>10}" for c in columns))
    for prop in record["estimate"]:
        print(f"{prop:<10}" + "".join(f"{record[c][prop]:>10.1f}" for c in columns))
    for path in paths:
        print(f"wrote {path}")
    return 0


def _sample_world_model(task, args: argparse.Namespace) -> int:
    from zoo.video_sampling import sample_rollout

    if args.grasp is not None or args.class_name or args.prompt or args.image:
        raise UsageError("a world_model checkpoint rolls out --val-index N or --lerobot DIR")
    paths, psnr = sample_rollout(
        task, args.val_index, args.lerobot, args.episode, args.start, args.horizon, args.out,
        args.zero_actions, args.guidance, args.steps, args.camera, args.action,
    )  # fmt: skip
    if psnr:
        print("PSNR per step (dB): " + " ".join(f"{p:.2f}" for p in psnr))
    for path in paths:
        print(f"wrote {path}")
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from zoo.runs import RunFolder, compose

    recipe = _load(args)
    comp = compose(recipe)
    print(recipe.to_yaml(), end="")
    print(f"# run:  {RunFolder.of(recipe).path}")
    print(f"# hash: {recipe.hash}")
    cache = getattr(comp.datamodule, "cache_dir", None)
    if cache is not None:
        print(f"# data: {cache}")
    for stage, sub in recipe.requires.items():
        print(f"# requires.{stage}: {sub.name} {sub.hash}")
    return 0


def _datamodule(args: argparse.Namespace):
    from zoo.runs import compose

    datamodule = compose(_load(args)).datamodule
    if not hasattr(datamodule, "splits"):
        raise UsageError(f"{args.recipe}: its datamodule has no shapes to picture")
    return datamodule


def _picture(datamodule, split: str, count: int, out: Path) -> Path:
    from zoo.viz.grasp_figure import plot_shapes_with_grasps

    datamodule.setup()
    if split not in datamodule.splits:
        raise UsageError(
            f"split {split!r} is empty or unknown; splits: {', '.join(datamodule.splits)}"
        )
    data = datamodule.splits[split]
    picks = range(min(count, len(data)))
    titles = [f"{split} {i}: {data.families[data.arrays['family'][i]]}" for i in picks]
    return plot_shapes_with_grasps(
        [data.mesh(i) for i in picks], [data.grasp(i, 0) for i in picks], out, titles=titles
    )


def cmd_prepare(args: argparse.Namespace) -> int:
    datamodule = _datamodule(args)
    if hasattr(datamodule, "write_preview"):  # voxel grids, robot video: their own picture
        folder = datamodule.prepare_data()
        counts = "; ".join(f"{k} {v}" for k, v in datamodule.describe().items())
        print(f"prepared {folder} ({counts})")
        print(f"picture: {datamodule.write_preview(args.picture or folder / 'preview.png')}")
        return 0
    folder = datamodule.prepare_data()
    datamodule.setup()
    counts = ", ".join(f"{k} {len(v)}" for k, v in datamodule.splits.items())
    print(f"prepared {folder} ({counts} shapes)")
    picture = _picture(datamodule, "train", 4, args.picture or folder / "preview.png")
    print(f"picture: {picture}")
    grasps = write_val_grasps(datamodule, folder / "grasps")
    print(f"val grasps for `zoo sample --grasp`: {grasps}/val_0000.json ...")
    return 0


def write_val_grasps(datamodule, folder: Path, count: int = 8) -> Path:
    """Grasp 0 of the first ``count`` val shapes as grasp files (docs/DATA.md)."""
    from zoo.geometry.grasp_file import write_grasp_file

    val = datamodule.splits["val"]
    for i in range(min(count, len(val))):
        grasp = val.grasp(i, 0)
        if grasp is not None:
            write_grasp_file(folder / f"val_{i:04d}.json", grasp)
    return folder


def cmd_show_data(args: argparse.Namespace) -> int:
    if args.count < 1:
        raise UsageError("--count must be at least 1")
    picture = _picture(_datamodule(args), args.split, args.count, args.out)
    print(f"picture: {picture}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from zoo.registry import kind_registries, list_entries

    if args.kinds:
        rows = [(r.kind, r.source, r.base) for r in kind_registries()]
        width = max(len(k) for k, _, _ in rows)
        source_width = max(len(s) for _, s, _ in rows)
        for kind, source, base in rows:
            print(f"{kind:<{width}}  {source:<{source_width}}  {base}".rstrip())
        return 0
    entries = list_entries(args.pattern)
    if not entries:
        print(f"no component matches {args.pattern!r}")
        return 0
    width = max(len(e.full_name) for e in entries)
    source_width = max(len(e.source) for e in entries)
    for e in entries:
        print(f"{e.full_name:<{width}}  {e.source:<{source_width}}  {e.target}")
    return 0


def cmd_runs(args: argparse.Namespace) -> int:
    from zoo.paths import runs_root
    from zoo.run_folder import list_runs

    runs = list_runs()
    if not runs:
        print(f"no runs under {runs_root()}")
        return 0
    for run in runs:
        status = "finished" if run.finished else "unfinished"
        summary = ""
        if run.finished:
            m = run.metrics()
            summary = "  ".join(f"{k} {v:.4f}" for k, v in list(m["metrics"].items())[:4])
        print(f"{run.path.parent.name:<24} {run.path.name}  {status:<10}  {summary}")
    return 0


#: a table with more metrics than this prints one metric a line, the rows across
WIDE_TABLE = 10


def format_metrics(result: dict) -> str:
    """A run's metrics: a table per split for ``split/row/metric`` keys (the seed's Table III),
    else aligned ``key value`` lines; columns are marked ↑ or ↓ by the run's
    ``higher_is_better``. A table of more than :data:`WIDE_TABLE` metrics (seed 002's per
    property) is printed with the metrics down and the rows across."""
    higher_is_better = result.get("higher_is_better") or {}
    metrics = result.get("metrics", {})
    lines = [f"{result.get('recipe')} ({result.get('stage')}, {result.get('hash')})"]
    tables: dict[str, dict[str, dict[str, float | None]]] = {}
    flat = {}
    for key, value in metrics.items():
        parts = key.split("/")
        if len(parts) == 3:
            tables.setdefault(parts[0], {}).setdefault(parts[1], {})[parts[2]] = value
        else:
            flat[key] = value
    width = max((len(k) for k in flat), default=10)
    lines += [f"  {k:<{width}}  {_number(v)}" for k, v in sorted(flat.items())]
    arrows = {True: " ↑", False: " ↓", None: ""}  # None: a measure, neither way better
    for split, rows in tables.items():
        columns = list(dict.fromkeys(m for row in rows.values() for m in row))
        head = [f"{c}{arrows[higher_is_better.get(c, True)]}" for c in columns]
        lines.append(f"\n{split}:")
        if len(columns) > WIDE_TABLE:  # many metrics (per property): they run down the page
            width = max(len(h) for h in head)
            lines.append("  " + " " * width + "".join(f"{r:>12}" for r in rows))
            for c, h in zip(columns, head, strict=True):
                cells = "".join(f"{_number(values.get(c)):>12}" for values in rows.values())
                lines.append(f"  {h:<{width}}{cells}")
            continue
        name_width = max(len(r) for r in rows)
        cell = max(12, 1 + max(len(h) for h in head))  # a space between long headers
        lines.append("  " + " " * name_width + "".join(f"{h:>{cell}}" for h in head))
        for row, values in rows.items():
            lines.append(
                f"  {row:<{name_width}}"
                + "".join(f"{_number(values.get(c)):>{cell}}" for c in columns)
            )
    times = result.get("wall_time_s", {})
    if times:
        lines.append("  wall time: " + ", ".join(f"{k} {v:.0f} s" for k, v in times.items()))
    return "\n".join(lines)


def _number(value: float | None) -> str:
    if value is None or value != value:
        return "n/a"
    return f"{value:.4f}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"


COMMANDS = {
    "fit": cmd_fit,
    "show": cmd_show,
    "eval": cmd_eval,
    "sample": cmd_sample,
    "touches": cmd_touches,
    "sweep": cmd_sweep,
    "compare": cmd_compare,
    "prepare": cmd_prepare,
    "show-data": cmd_show_data,
    "list": cmd_list,
    "runs": cmd_runs,
}

if __name__ == "__main__":
    sys.exit(main())
