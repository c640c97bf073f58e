"""Throughput of the pre-grasp paper's pre-grasp pipeline on one mesh of each built-in family.

Three stages, timed separately on the same meshes and views (one depth view each, the
settings of ``recipes/grasp_net.yaml``'s data node):

1. **Sampling and collision checking against the seen cloud**
   (:func:`zoo.systems.pregrasp.antipodal.sample_candidates`): candidates proposed (seen pairs and
   one-contact axes, ``approaches`` each) and checked against every seen point in one
   broadcast, per second; the kept ones per second beside it. Goal (issue 18): >= 1,000
   candidates sampled and collision-checked a second on this 2-core CPU.
2. **Judging on the true mesh** (:func:`zoo.systems.pregrasp.grasp_quality.judge_grasps`): the open
   gripper's collision query, the pads' ray casts and the Ferrari-Canny metric, per candidate.
3. **Scoring** by the grasp model (``task/grasp_net``'s PointNet at the recipe's size, untrained:
   the cost does not depend on the weights): candidates scored a second at one view's 64
   candidates and at a batch of 16 views.

Each figure is the median of ``--rounds`` rounds; the view is made once a mesh, outside the
timings. Usage: ``python benchmarks/grasp_sampling.py [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

import numpy as np
import torch

from zoo.geometry.occupancy import OccupancyOracle
from zoo.geometry.shapes import FAMILIES, make_shape
from zoo.recipe import load_recipe
from zoo.registry import GRASP_EVALUATORS
from zoo.systems.pregrasp.antipodal import sample_candidates
from zoo.systems.pregrasp.datamodule import ViewSettings
from zoo.systems.pregrasp.depth_view import depth_view, random_camera
from zoo.systems.pregrasp.grasp_quality import (
    TORSIONAL_FRICTION_M,
    close_jaws,
    ferrari_canny,
    judge_grasps,
    mass_properties,
)


def settings_of(recipe: str) -> tuple[ViewSettings, dict]:
    cfg = load_recipe(recipe).cfg
    keys = ViewSettings.__dataclass_fields__
    return ViewSettings(**{k: v for k, v in cfg["data"].items() if k in keys}), cfg["task"]


def median_seconds(fn, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def time_family(family: str, settings: ViewSettings, rounds: int) -> dict[str, float]:
    """The three stages' figures on one mesh of ``family`` (module docstring)."""
    scale = 1.0 / settings.cube_side_m
    gripper = settings.gripper(scale)
    rng = np.random.default_rng((0, 18, FAMILIES.index(family)))
    mesh = make_shape(family, rng)
    oracle = OccupancyOracle(mesh)
    view = depth_view(
        oracle, random_camera(rng), rng, settings.view_points, settings.view_resolution
    )
    sample = partial(
        sample_candidates, view.points, view.normals, gripper, np.random.default_rng(1),
        settings.candidates, settings.approaches, settings.mu,
    )  # fmt: skip
    t_sample = median_seconds(sample, rounds)
    found = sample()
    centre, radius = mass_properties(mesh)
    judge = partial(
        judge_grasps, oracle, centre, radius, gripper, found.poses, scale, settings.mu,
        settings.epsilon_min,
    )  # fmt: skip
    t_judge = median_seconds(judge, rounds)
    closure = close_jaws(oracle, gripper, found.poses)
    eps = partial(
        ferrari_canny, closure.contacts, -closure.normals, centre, radius, settings.mu,
        TORSIONAL_FRICTION_M * scale,
    )  # fmt: skip
    t_eps = median_seconds(eps, rounds)
    return {
        "checked/s": found.checked / t_sample,
        "kept/s": len(found) / t_sample,
        "kept": len(found),
        "judged/s": len(found) / t_judge,
        "epsilon share": t_eps / t_judge,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--recipe", default="recipes/grasp_net.yaml")
    args = parser.parse_args()
    settings, task = settings_of(args.recipe)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; {args.rounds} rounds")
    print(f"{'family':<13}{'checked/s':>10}{'kept/s':>9}{'kept':>6}{'judged/s':>10}"
          f"{'epsilon share of judging':>26}")  # fmt: skip
    for family in FAMILIES:
        r = time_family(family, settings, args.rounds)
        print(
            f"{family:<13}{r['checked/s']:>10.0f}{r['kept/s']:>9.0f}{r['kept']:>6}"
            f"{r['judged/s']:>10.0f}{r['epsilon share']:>26.0%}"
        )
    net = GRASP_EVALUATORS.build(dict(task["evaluator"]), "task.evaluator").eval()
    points = int(task["points"])
    params = sum(p.numel() for p in net.parameters())
    print(f"\ngrasp model ({params:,} parameters, {points} points a candidate):")
    with torch.no_grad():
        for views in (1, 16):
            x = torch.randn(views * settings.candidates, points, 3)
            t = median_seconds(partial(net, x), args.rounds)
            print(f"  {views:>2} view(s) x {settings.candidates}: {len(x) / t:,.0f} candidates/s")


if __name__ == "__main__":
    main()
