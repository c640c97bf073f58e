"""Seconds per object for 100 sampling steps of the pre-grasp paper's voxel latent diffusion: zoo's
UNet (``denoiser/unet`` as ``recipes/voxel_ldm_class.yaml`` configures it) beside MONAI's
``DiffusionModelUNet`` (``spatial_dims=3``) at the same configuration, in the same run.

A step is counted in network evaluations: classifier-free guidance evaluates the conditional
and the unconditional model (one network call on a batch of both), so 100 guided Euler steps
are 200 evaluations of one object; a Heun sampler would double them again. Both networks get
the same input: 8^3 x 4 latents, a class embedding of 64 as the pooled vector (FiLM for zoo,
MONAI's ``class_labels`` embedding) and as one cross-attention token (``context``).

Timed in one process, the two networks alternating each round, the median over ``--rounds``,
at batch 1 and batch 16 (objects sampled together; the network sees twice as many with CFG).
Reported beside the timings: parameters, the checkpoint size of the CPU model (UNet + VAE,
as ``torch.save`` writes the weights) against the paper's 1.4 GB, and the paper-size model of
``recipes/paper/voxel_ldm_class.yaml``, timed for a few steps and extrapolated (``--paper``).

Goals (issue 12): at most 6 s per object at 100 steps with CFG (the paper's figure on an RTX
4090), and at least as fast as MONAI's UNet at equal size.

Usage: ``pip install -e ".[bench]"`` (MONAI), then
``python benchmarks/voxel_sampling.py [--rounds 3] [--steps 100] [--paper]``.
"""

from __future__ import annotations

import argparse
import io
import statistics
import time

import torch

from zoo.models.condition import Condition
from zoo.recipe import load_recipe
from zoo.registry import DENOISERS, VAES

LATENT = (4, 8, 8, 8)
COND = 64  # the class embedding of recipes/voxel_ldm_class.yaml, MONAI's context width
N_CLASSES = 4


def zoo_unet(recipe: str) -> torch.nn.Module:
    """The recipe's denoiser, its condition as wide as the recipe's class embedding."""
    task = load_recipe(recipe).cfg["task"]
    width = int(task["conditioner"]["dim"])
    return DENOISERS.build(
        dict(task["denoiser"]), shape=LATENT, cond_dim=width, token_dim=width
    ).eval()


def monai_unet(zoo_net: torch.nn.Module, base: int | None = None) -> torch.nn.Module:
    """MONAI's DiffusionModelUNet at zoo's configuration: the same channels per level (or
    ``base`` times zoo's multipliers), blocks, attention levels, heads and groups;
    cross-attention to a 64-wide context and a class embedding added to the time embedding.
    At the same channels MONAI's UNet is larger (its attention levels are transformer blocks
    with a feed-forward layer, its up path has a block more a level)."""
    from monai.networks.nets import DiffusionModelUNet

    widths = [zoo_net.down[i].res[0].conv1.out_channels for i in range(len(zoo_net.down))]
    if base is not None:
        widths = [base * w // widths[0] for w in widths]
    attention = [
        not isinstance(zoo_net.down[i].self_attn[0], torch.nn.Identity) for i in range(len(widths))
    ]
    heads = next(
        lvl.self_attn[0].heads
        for lvl in zoo_net.down
        if not isinstance(lvl.self_attn[0], torch.nn.Identity)
    )
    return DiffusionModelUNet(
        spatial_dims=3, in_channels=LATENT[0], out_channels=LATENT[0],
        num_res_blocks=len(zoo_net.down[0].res), channels=widths, attention_levels=attention,
        norm_num_groups=8, num_head_channels=[w // heads for w in widths],
        with_conditioning=True, cross_attention_dim=COND, num_class_embeds=N_CLASSES,
    ).eval()  # fmt: skip


def parameters(net: torch.nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


def weight_bytes(*nets: torch.nn.Module) -> int:
    buffer = io.BytesIO()
    torch.save([n.state_dict() for n in nets], buffer)
    return buffer.getbuffer().nbytes


@torch.no_grad()
def sample_seconds(net: torch.nn.Module, kind: str, batch: int, steps: int) -> float:
    """Wall time of ``steps`` guided Euler steps for ``batch`` objects (2 * batch per call)."""
    n = 2 * batch
    x = torch.randn(n, *LATENT)
    emb = torch.randn(n, COND if kind == "monai" else net.cond_dim)
    labels = torch.randint(0, N_CLASSES, (n,))
    cond = Condition(pooled=emb, tokens=emb[:, None])
    start = time.perf_counter()
    for i in range(steps):
        t = torch.full((n,), i / steps)
        if kind == "zoo":
            v = net(x, t, cond)
        else:
            v = net(x, t * 1000, context=emb[:, None], class_labels=labels)
        out_c, out_u = v.chunk(2)
        guided = out_u + 2.0 * (out_c - out_u)
        x = x + torch.cat([guided, guided]) / steps
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--recipe", default="recipes/voxel_ldm_class.yaml")
    parser.add_argument("--paper", action="store_true", help="also time the paper-size model")
    args = parser.parse_args()
    torch.manual_seed(0)
    ours = zoo_unet(args.recipe)
    same_config = monai_unet(ours)
    # the MONAI UNet whose parameter count is closest to zoo's (channels a multiple of 8)
    same_size = min((monai_unet(ours, c) for c in range(8, 65, 8)),
                    key=lambda n: abs(parameters(n) - parameters(ours)))  # fmt: skip
    peers = {"MONAI, same configuration": same_config, "MONAI, same size": same_size}
    vae_node = load_recipe("recipes/voxel_vae.yaml").cfg["task"]["vae"]
    vae = VAES.build(dict(vae_node))
    print(
        f"threads: {torch.get_num_threads()}, steps: {args.steps}, guidance: CFG (2 evaluations a step)"
    )
    print(f"parameters: zoo UNet {parameters(ours):,}, voxel VAE {parameters(vae):,}; "
          + ", ".join(f"{k} {parameters(n):,} (channels {n.block_out_channels})"
                      for k, n in peers.items()))  # fmt: skip
    size = weight_bytes(ours, vae)
    print(f"CPU model weights (UNet + VAE): {size / 2**20:.1f} MiB (the seed: 1.4 GB)")
    print(
        f"\n{'peer':<26} {'batch':>5} {'zoo s/object':>13} {'peer s/object':>14} {'peer / zoo':>11}"
    )
    for name, theirs in peers.items():
        for batch in (1, 16):
            sample_seconds(ours, "zoo", batch, 2)  # warm-up
            sample_seconds(theirs, "monai", batch, 2)
            times = {"zoo": [], "monai": []}
            for r in range(args.rounds):
                pair = [("zoo", ours), ("monai", theirs)]
                for kind, net in pair if r % 2 == 0 else pair[::-1]:
                    times[kind].append(sample_seconds(net, kind, batch, args.steps) / batch)
            z, m = statistics.median(times["zoo"]), statistics.median(times["monai"])
            print(f"{name:<26} {batch:>5} {z:>13.3f} {m:>14.3f} {m / z:>10.2f}x")
    if args.paper:
        paper = zoo_unet("recipes/paper/voxel_ldm_class.yaml")
        few = 3
        sample_seconds(paper, "zoo", 1, 1)
        seconds = sample_seconds(paper, "zoo", 1, few) / few * args.steps
        print(f"\npaper-size UNet: {parameters(paper):,} parameters, "
              f"{weight_bytes(paper) / 2**30:.2f} GiB of weights; "
              f"{seconds:.1f} s per object at {args.steps} guided steps, batch 1 "
              f"(extrapolated from {few} steps)")  # fmt: skip


if __name__ == "__main__":
    main()
