"""Frames per second of the visual-prediction paper's autoregressive rollout at 64x64: zoo's world
model (``recipes/world_model_diff.yaml``: ``denoiser/unet`` with ``dims: 2``, the action
conditioner, the task's rollout loop) beside diffusers' ``UNet2DModel`` at the same channels, blocks
and attention levels, in the same run.

A frame is 10 flow-matching Euler steps (``--steps``); with classifier-free guidance over
actions each step evaluates the conditional and the unconditional model (one network call on a
batch of both). Both networks see the same input: the noisy frame with the 5 past frames
stacked on its channels (18 channels) and a 64-wide action vector (zoo: FiLM through its
multiplicative embedding; diffusers: ``class_embed_type="identity"``, added to the time
embedding). diffusers' GroupNorm gets 8 groups (its default 32 does not divide 16 channels),
and its attention heads zoo's width.

diffusers' UNet at the same configuration is larger (its up path has a block more a level), so
it is also timed at about zoo's parameter count (level-0 channels a multiple of 4, 4 GroupNorm
groups). Timed in one process, the two alternating each round, the median over ``--rounds``;
batch 1 and batch 16 rollouts (frames/s counts every frame of the batch). ``--sizes`` also times zoo's
model at wider level-0 channels, batch 1, CFG off: which size keeps a rollout one can watch
(at least 2 frames/s).

Goals (issue 14): at least 2 frames/s at batch 1 with CFG off on this 2-core CPU, and at least
as fast as diffusers' UNet at equal size.

Usage: ``pip install -e ".[bench]"`` (diffusers), then
``python benchmarks/rollout.py [--rounds 3] [--horizon 10] [--steps 10] [--sizes]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from zoo.recipe import load_recipe
from zoo.runs import compose

RECIPE = "recipes/world_model_diff.yaml"


def zoo_task(channels: int | None = None, guidance: float = 1.0):
    """The recipe's task (its UNet at ``channels`` for level 0 when given), for guidance
    ``guidance`` (2: CFG on)."""
    overrides = [f"task.guidance_scale={guidance}"]
    if channels is not None:
        overrides.append(f"task.denoiser.channels={channels}")
    return compose(load_recipe(RECIPE, overrides)).task.eval()


def diffusers_unet(task, base: int | None = None) -> torch.nn.Module:
    """diffusers' UNet2DModel at the configuration of ``task``'s UNet (module docstring), or
    with ``base`` times zoo's channel multipliers (4 GroupNorm groups then, so that any
    multiple of 4 divides)."""
    from diffusers import UNet2DModel

    net = task.denoiser
    widths = [level.res[0].conv1.out_channels for level in net.down]
    groups = 8
    if base is not None:
        widths = [base * w // widths[0] for w in widths]
        groups = 4
    attention = [not isinstance(level.self_attn[0], torch.nn.Identity) for level in net.down]
    heads = next(lvl.self_attn[0].heads for lvl, a in zip(net.down, attention, strict=True) if a)
    down = ["AttnDownBlock2D" if a else "DownBlock2D" for a in attention]
    up = ["AttnUpBlock2D" if a else "UpBlock2D" for a in reversed(attention)]
    return UNet2DModel(
        sample_size=task.frame_size, in_channels=net.shape[0] + net.concat_channels,
        out_channels=net.shape[0], block_out_channels=tuple(widths),
        layers_per_block=len(net.down[0].res), down_block_types=tuple(down),
        up_block_types=tuple(up), norm_num_groups=groups, attention_head_dim=widths[-1] // heads,
        class_embed_type="identity",
    ).eval()  # fmt: skip


def parameters(net: torch.nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


@torch.no_grad()
def zoo_seconds(task, batch: int, horizon: int, steps: int) -> float:
    """Wall time of a rollout of ``horizon`` frames for ``batch`` episodes, through the task."""
    k, a = task.context_frames, task.action_dim
    context = torch.rand(batch, k, task.channels, task.frame_size, task.frame_size)
    actions = torch.randn(batch, k + horizon - 1, a)
    index = torch.arange(batch)
    start = time.perf_counter()
    task.rollout(context, actions, index, "bench", horizon, steps=steps)
    return time.perf_counter() - start


@torch.no_grad()
def diffusers_seconds(net, task, batch: int, horizon: int, steps: int, cfg: bool) -> float:
    """The same rollout loop with diffusers' UNet (the action vector random, 64 wide)."""
    k, c, s = task.context_frames, task.channels, task.frame_size
    context = torch.rand(batch, k, c, s, s)
    width = net.config.block_out_channels[0] * 4  # the time embedding's width
    start = time.perf_counter()
    for _ in range(horizon):
        past = context.flatten(1, 2) * 2 - 1
        x = torch.randn(batch, c, s, s)
        emb = torch.randn(batch, width)
        for i in range(steps):
            t = torch.full((batch,), i / steps)
            if cfg:
                both = net(torch.cat([torch.cat([x, past], 1)] * 2), torch.cat([t, t]) * 1000,
                           class_labels=torch.cat([emb, torch.zeros_like(emb)])).sample  # fmt: skip
                cond, uncond = both.chunk(2)
                v = uncond + 2.0 * (cond - uncond)
            else:
                v = net(torch.cat([x, past], 1), t * 1000, class_labels=emb).sample
            x = x + v / steps
        context = torch.cat([context[:, 1:], ((x + 1) / 2).clamp(0, 1)[:, None]], 1)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--sizes", action="store_true", help="also time zoo at wider channels")
    args = parser.parse_args()
    torch.manual_seed(0)
    plain, guided = zoo_task(), zoo_task(guidance=2.0)
    guided.load_state_dict(plain.state_dict())
    same_config = diffusers_unet(plain)
    # the diffusers UNet whose parameter count is closest to zoo's (level-0 channels a multiple of 4)
    same_size = min((diffusers_unet(plain, c) for c in range(4, 33, 4)),
                    key=lambda n: abs(parameters(n) - parameters(plain.denoiser)))  # fmt: skip
    print(f"threads: {torch.get_num_threads()}, frames of a rollout: {args.horizon}, "
          f"Euler steps a frame: {args.steps}")  # fmt: skip
    print(f"parameters: zoo UNet {parameters(plain.denoiser):,} (+ action encoder "
          f"{parameters(plain.conditioner):,}); diffusers UNet2DModel at the same configuration "
          f"{parameters(same_config):,} (channels {same_config.config.block_out_channels}), at "
          f"about the same size {parameters(same_size):,} "
          f"(channels {same_size.config.block_out_channels})")  # fmt: skip
    print(f"\n{'diffusers':<12} {'CFG':<4} {'batch':>5} {'zoo frames/s':>13} "
          f"{'diffusers frames/s':>19} {'zoo / diffusers':>16}")  # fmt: skip
    peers = {"same config": same_config, "same size": same_size}
    for peer, theirs in peers.items():
        for cfg, task in (("off", plain), ("on", guided)):
            for batch in (1, 16):
                frames = batch * args.horizon
                zoo_seconds(task, batch, 1, 2)  # warm-up
                diffusers_seconds(theirs, task, batch, 1, 2, cfg == "on")
                times: dict[str, list[float]] = {"zoo": [], "diffusers": []}
                for r in range(args.rounds):
                    for kind in ["zoo", "diffusers"][:: 1 if r % 2 == 0 else -1]:
                        if kind == "zoo":
                            seconds = zoo_seconds(task, batch, args.horizon, args.steps)
                        else:
                            seconds = diffusers_seconds(
                                theirs, task, batch, args.horizon, args.steps, cfg == "on"
                            )
                        times[kind].append(frames / seconds)
                z, d = statistics.median(times["zoo"]), statistics.median(times["diffusers"])
                print(f"{peer:<12} {cfg:<4} {batch:>5} {z:>13.2f} {d:>19.2f} {z / d:>15.2f}x")
    if args.sizes:
        print(f"\nzoo at wider level-0 channels, batch 1, CFG off ({args.horizon} frames):")
        for channels in (16, 32, 48, 64):
            task = zoo_task(channels)
            zoo_seconds(task, 1, 1, 2)
            fps = statistics.median(
                args.horizon / zoo_seconds(task, 1, args.horizon, args.steps)
                for _ in range(args.rounds)
            )
            print(f"  channels {channels:>3} ({parameters(task.denoiser):>10,} parameters): "
                  f"{fps:6.2f} frames/s")  # fmt: skip


if __name__ == "__main__":
    main()
