"""``zoo sweep SWEEP``: a grid of overrides over a base recipe, run point by point."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="run a sweep: a grid of overrides over a base recipe")
    p.add_argument("sweep", type=Path, help="sweep YAML file (recipes/sweeps/)")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="list the points, which are finished and the time the others will take, and stop",
    )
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


def run(args: argparse.Namespace) -> int:
    from zoo.sweep import describe, load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    if args.dry_run:
        n = len(sweep.points)
        print(f"sweep {sweep.name}: {n} point{'' if n == 1 else 's'} over {sweep.recipe_path}")
        print(describe(sweep))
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
    print(describe(sweep))
    print(f"state: {sweep.state_file}")
    return 1 if any(p.status == "failed" for p in sweep.points) else 0
