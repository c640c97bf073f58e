"""``zoo sample CHECKPOINT``: what a trained model makes, handed to its system's sampler.

Each system's ``sample.py`` (``zoo/systems/<name>/sample.py``) holds its ``sample_command``;
this module checks that the options given belong to the checkpoint's system and dispatches.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from zoo.errors import UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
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


def run(args: argparse.Namespace) -> int:
    from zoo.checkpoint import load
    from zoo.systems.pregrasp.grasp_net import GraspNetTask
    from zoo.systems.vision_to_touch.estimation import TactileEstimationTask
    from zoo.systems.voxel_ldm.ldm import VoxelLDMTask
    from zoo.systems.world_model.task import WorldModelTask

    task = load(args.checkpoint)
    world_only = [args.lerobot, args.episode, args.camera, args.action, args.horizon]
    if isinstance(task, WorldModelTask):
        from zoo.systems.world_model.sample import sample_command

        return sample_command(task, args)
    if any(v is not None for v in world_only) or args.zero_actions:
        raise UsageError(
            "--lerobot, --episode, --camera, --action, --horizon and --zero-actions are for "
            "world_model checkpoints"
        )
    if isinstance(task, GraspNetTask):
        from zoo.systems.pregrasp.sample import sample_command

        return sample_command(task, args)
    if args.mesh is not None:
        raise UsageError("--mesh is for grasp_net checkpoints")
    if isinstance(task, TactileEstimationTask):
        from zoo.systems.vision_to_touch.sample import sample_command

        return sample_command(task, args)
    if isinstance(task, VoxelLDMTask):
        from zoo.systems.voxel_ldm.sample import sample_command

        return sample_command(task, args)
    if args.class_name or args.prompt or args.image or args.guidance is not None:
        raise UsageError("--class, --prompt, --image and --guidance are for voxel_ldm checkpoints")
    from zoo.systems.shape_from_grasp.sample import sample_command

    return sample_command(args)
