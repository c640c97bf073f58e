"""``zoo sample`` of a ``grasp_net`` checkpoint: the top-k parallel-jaw grasps on a mesh file.

The mesh is normalised into the cube like the built-in shapes (its longest side is then 0.9 of
the data's ``cube_side_m`` metres, and the gripper is scaled with it), seen from one random
camera (``--seed``), and its antipodal candidates are scored by the model. The best ``k`` are
written as JSON (4 x 4 hand-to-object poses in the cube, the seen pair's width where both
contacts were seen, the model's probability of success, and, since the mesh is the true shape,
whether the grasp holds by force closure and its epsilon) and drawn on the mesh.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from zoo.checkpoint import recipe_datamodule
from zoo.errors import UsageError
from zoo.registry import SAMPLERS
from zoo.systems.pregrasp.grasp_net import GraspNetTask
from zoo.tasks.sampler import Sampler


@torch.no_grad()
def grasps_to_files(
    task: GraspNetTask, mesh_path: Path, top_k: int, out: Path, seed: int = 0,
    repair: bool = False,
) -> tuple[dict[str, Any], list[Path]]:  # fmt: skip
    """The record of the top ``top_k`` grasps on ``mesh_path`` and the files written under
    ``out``: ``<stem>_grasps.json`` and ``<stem>_grasps.png`` (module docstring).

    Raises:
        UsageError: ``top_k`` < 1, or an unreadable or not watertight mesh; nothing is written.
    """
    from zoo.geometry.mesh_io import load_mesh
    from zoo.systems.pregrasp.datamodule import label_view
    from zoo.systems.pregrasp.grasps_on_meshes import draw_grasps

    if top_k < 1:
        raise UsageError(f"--top-k must be at least 1, got {top_k}")
    settings = recipe_datamodule(task).settings
    mesh = load_mesh(mesh_path, repair=repair)
    scale = 1.0 / settings.cube_side_m
    view = label_view(mesh, scale, np.random.default_rng((seed, 8)), settings, str(mesh_path))
    n = int(view["mask"].sum())
    if n == 0:
        raise UsageError(f"{mesh_path}: the view gave no collision-free candidate; try --seed")
    task.eval()
    logits = task.score_candidates(
        torch.from_numpy(view["cloud"][None]).to(task.device),
        torch.from_numpy(view["poses"][None, :n]).to(task.device),
        torch.tensor([scale], device=task.device),
    )[0]
    probability = torch.sigmoid(logits).cpu().numpy()
    order = np.argsort(-probability, kind="stable")[:top_k]
    grasps = [
        {
            "rank": r + 1,
            "pose": view["poses"][i].astype(float).round(6).tolist(),
            "width": None if np.isnan(view["widths"][i]) else float(view["widths"][i]),
            "score": float(probability[i]),
            "success": bool(view["success"][i]),
            "epsilon": float(view["epsilon"][i]),
        }
        for r, i in enumerate(order)
    ]
    record = {
        "mesh": str(mesh_path),
        "camera": view["camera"].astype(float).tolist(),
        "candidates": n,
        "scale": scale,
        "frame": "hand -> object cube; z approach, x closing, origin at the hand's base",
        "grasps": grasps,
    }
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(mesh_path).stem
    json_path = out / f"{stem}_grasps.json"
    json_path.write_text(json.dumps(record, indent=1))
    png = draw_grasps(
        out / f"{stem}_grasps.png", mesh, view["cloud"], view["poses"][order],
        view["success"][order], settings.gripper(scale),
        f"{stem}: the model's top {len(order)} of {n}",
    )  # fmt: skip
    return record, [json_path, png]


@SAMPLERS.register("grasp_net")
class GraspSampler(Sampler):
    """``zoo sample`` of a grasp_net checkpoint: the top-k parallel-jaw grasps on ``--mesh``,
    printed, as JSON and as a picture."""

    summary = "the top-k parallel-jaw grasps on a mesh file"
    tiny_arguments = ("--mesh", "{box_mesh}", "--top-k", "2")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--mesh", type=Path, help="a watertight mesh file to find the top-k grasps on"
        )
        parser.add_argument("--top-k", type=int, default=10, help="grasps kept (>= 1)")
        parser.add_argument("--seed", type=int, default=0, help="seed of the view and candidates")

    def sample(self, task: GraspNetTask, args: argparse.Namespace) -> list[Path]:
        if args.mesh is None:
            raise UsageError("a grasp_net checkpoint ranks grasps on --mesh FILE")
        if args.top_k < 1:  # before anything is loaded or written
            raise UsageError(f"--top-k must be at least 1, got {args.top_k}")
        record, paths = grasps_to_files(task, args.mesh, args.top_k, args.out, args.seed)
        print(f"{'rank':>4} {'score':>7} {'force closure':>14} {'epsilon':>8}")
        for g in record["grasps"]:
            print(f"{g['rank']:>4} {g['score']:>7.3f} {str(g['success']):>14} {g['epsilon']:>8.4f}")
        return paths
