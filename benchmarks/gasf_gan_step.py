"""The Vision2Touch paper's GAN: zoo's training steps per second against a plain PyTorch loop of the
same networks and losses, and images per second at inference.

Both loops train ``task/gasf_gan`` as ``recipes/vision_to_touch.yaml`` builds it (U-Net
generator, PatchGAN critic, cluster fusion; the frozen networks of the required stages keep
their initial weights, which costs the same) on the same pre-built batches of 64² images and
their properties, one after the other in this process, alternating rounds:

- plain: per batch, the critic's WGAN-GP step, then on every ``n_critic``-th batch the
  generator's (adversarial + feature matching + estimation) step, written out with
  :mod:`zoo.systems.vision_to_touch.gan_losses` in a Python loop;
- zoo: ``lightning.Trainer.fit`` of the task with zoo's callbacks (per-step seeds, one step a
  batch, the non-finite-loss guard, the epoch summary, a checkpoint), without logger or
  progress bar.

Inference: :meth:`GASFGANTask.estimate` (generate the code, read the properties back) in eval
mode without gradients, at batch 1 and 64.

Usage: ``python benchmarks/gasf_gan_step.py [--steps 60] [--batch 32] [--rounds 3]``. Steps are
timed from the second to the last.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
import train_overhead  # benchmarks/: the same Lightning fit, timed the same way

from zoo.callbacks import NonFiniteLoss, OneStepPerBatch, StepSeed
from zoo.recipe import load_recipe
from zoo.registry import TASKS
from zoo.systems.vision_to_touch.gan_losses import (
    estimation_loss,
    feature_matching_loss,
    gradient_penalty,
    wasserstein_critic_loss,
)

RECIPE = "recipes/vision_to_touch.yaml"


def build_task():
    torch.manual_seed(0)
    return TASKS.build(load_recipe(RECIPE).cfg["task"], "task")


def make_batches(steps: int, batch: int, size: int = 64) -> list[dict[str, torch.Tensor]]:
    g = torch.Generator().manual_seed(0)
    out = []
    for i in range(steps):
        properties = torch.rand(batch, 5, 15, generator=g) * 100
        out.append({
            "image": torch.rand(batch, 3, size, size, generator=g),
            "properties": properties,
            "target": properties.mean(1),
            "index": torch.arange(i * batch, (i + 1) * batch),
        })  # fmt: skip
    return out


def plain(task, batches) -> float:
    opt_critic, opt_generator = task.configure_optimizers()
    task.train()
    task.clusters.eval()
    for i, batch in enumerate(batches):
        if i == 1:
            start = time.perf_counter()
        images, real = batch["image"], task.code.encode(batch["properties"])
        with torch.no_grad():
            clusters = task.clusters.assign(images, batch["target"])
        update_generator = (i + 1) % task.n_critic == 0
        with torch.set_grad_enabled(update_generator):
            fusion = task.fusion(clusters, task.generator.bottleneck_size(task.code.size))
            fake = task.generator(images, task.code.size, fusion)
        scores = task.critic(torch.cat([images, images]), torch.cat([real, fake.detach()]))
        real_scores, fake_scores = scores.chunk(2)
        penalty = gradient_penalty(task.critic, images, real, fake, torch.rand(len(real)))
        critic_loss = wasserstein_critic_loss(real_scores, fake_scores) + task.gp_weight * penalty
        opt_critic.zero_grad(set_to_none=True)
        critic_loss.backward()
        opt_critic.step()
        if update_generator:
            task.critic.requires_grad_(False)  # (zoo's task restores it in a finally)
            fake_features = task.critic.features(images, fake)
            with torch.no_grad():
                real_features = task.critic.features(images, real)
            loss = (
                -fake_features[-1].mean()
                + task.alpha * feature_matching_loss(real_features, fake_features)
                + task.beta * estimation_loss(fake, real)
            )
            opt_generator.zero_grad(set_to_none=True)
            loss.backward()
            opt_generator.step()
            task.critic.requires_grad_(True)
    return (len(batches) - 1) / (time.perf_counter() - start)


def zoo_fit(task, batches, folder: Path) -> float:
    """train_overhead's Lightning fit, with the callbacks `zoo fit` adds that a manually
    optimised task goes through: per-step seeds, one step a batch, the non-finite-loss guard."""
    callbacks = (StepSeed(0), OneStepPerBatch(), NonFiniteLoss("stop", lambda: None))
    return train_overhead.zoo_fit(task, batches, folder, callbacks)


@torch.no_grad()
def images_per_second(task, batch: int, repeats: int) -> float:
    task.eval()
    images = torch.rand(batch, 3, 64, 64)
    task.estimate(images)  # warm up
    start = time.perf_counter()
    for _ in range(repeats):
        task.estimate(images)
    return batch * repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, batch {args.batch}, "
          f"{args.steps} steps a round")  # fmt: skip
    train_overhead.compare_rounds(
        args.rounds, build_task, lambda task: make_batches(args.steps, args.batch), plain, zoo_fit
    )
    task = build_task()
    for batch, repeats in ((1, 50), (64, 5)):
        print(
            f"inference, batch {batch:2d}: {images_per_second(task, batch, repeats):8.1f} images/s"
        )


if __name__ == "__main__":
    main()
