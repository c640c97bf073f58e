"""zoo's training-step throughput against a plain PyTorch loop on the same model and batches.

Both loops run the main job's flow stage (``task/latent_flow`` from
``recipes/cond_fm_contacts.yaml``, with a constant learning rate: ResMLP 256 x 4, flow
matching, contacts and normals through a PointNet) on the same pre-built batches, one after the other in this process, alternating
rounds so that neither gets a warmer machine:

- plain: ``loss = task.loss(batch, "train"); loss.backward(); opt.step()`` in a Python loop;
- zoo: ``lightning.Trainer.fit`` of the same task with zoo's callbacks (best checkpoint,
  epoch summary), as ``zoo fit`` builds it, without a logger or a progress bar.

Usage: ``python benchmarks/train_overhead.py [--steps 300] [--batch 256] [--rounds 3]``.
Prints steps/s of each and their ratio (zoo / plain; 1.0 means no overhead), best-of and
median over the rounds. Steps are timed from the second to the last: Lightning's set-up and the
checkpoint that ``zoo fit`` writes when training ends are not per-step costs.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import ModelCheckpoint

from zoo.callbacks import EpochSummary
from zoo.recipe import load_recipe
from zoo.registry import TASKS


def build_task():
    # a constant rate: the plain loop has no scheduler to step (the schedule costs nothing)
    recipe = load_recipe("recipes/cond_fm_contacts.yaml", ["task.lr_schedule=constant"])
    torch.manual_seed(0)
    return TASKS.build(recipe.cfg["task"], "task")


def make_batches(
    task, steps: int, batch: int, n_shapes: int = 2000, contacts: int = 16
) -> list[dict]:
    g = torch.Generator().manual_seed(0)
    task._latents["train"] = torch.randn(n_shapes, task.vae.latent_dim, generator=g)
    task._latents["val"] = task._latents["train"]
    task._cond_latents["train"] = torch.randn(n_shapes, 4, task.vae.latent_dim, generator=g)
    out = []
    for _ in range(steps):
        n = torch.randn(batch, contacts, 3, generator=g)
        out.append(
            {
                "index": torch.randint(n_shapes, (batch,), generator=g),
                "grasp": torch.randint(4, (batch,), generator=g),
                "contacts": torch.rand(batch, contacts, 3, generator=g) - 0.5,
                "normals": n / n.norm(dim=-1, keepdim=True),
                "contact_mask": torch.rand(batch, contacts, generator=g) > 0.3,
            }
        )
    return out


def plain(task, batches) -> float:
    opt = task.configure_optimizers()
    task.train()
    for i, batch in enumerate(batches):
        if i == 1:  # as for zoo: timed from the second step
            start = time.perf_counter()
        loss = task.loss(batch, "train")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return (len(batches) - 1) / (time.perf_counter() - start)


class Timer(L.Callback):
    """Steps per second from the second step's start to the last step's end: Lightning's set-up
    and the checkpoint written when training ends are not per-step costs."""

    def on_train_batch_start(self, trainer, *args) -> None:
        if trainer.global_step == 1:
            self.start = time.perf_counter()

    def on_train_batch_end(self, trainer, *args) -> None:
        self.end = time.perf_counter()
        self.rate = (
            (trainer.global_step - 1) / (self.end - self.start) if trainer.global_step > 1 else 0.0
        )


def zoo_fit(task, batches, folder: Path, callbacks: tuple = ()) -> float:
    """Steps/s of ``Trainer.fit`` of ``task`` on ``batches`` with zoo's checkpoint and summary
    callbacks, and ``callbacks`` before them."""
    timer = Timer()
    trainer = L.Trainer(
        max_steps=len(batches),
        accelerator="cpu",
        devices=1,
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
        default_root_dir=folder,
        callbacks=[
            *callbacks,
            ModelCheckpoint(dirpath=folder, save_last=True),
            EpochSummary(task.summary_keys, lambda s: None),
            timer,
        ],
    )
    task.on_fit_start = lambda: None  # latents are given: skip encoding a dataset
    loader = torch.utils.data.DataLoader(batches, batch_size=None, shuffle=False)
    trainer.fit(task, train_dataloaders=loader)
    return timer.rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, batch {args.batch}, {args.steps} steps a round"
    )
    compare_rounds(
        args.rounds,
        build_task,
        lambda task: make_batches(task, args.steps, args.batch),
        plain,
        zoo_fit,
    )


def compare_rounds(
    rounds: int,
    build: Callable[[], Any],
    batches_for: Callable[[Any], list],
    plain_loop: Callable[[Any, list], float],
    zoo_loop: Callable[[Any, list, Path], float],
) -> None:
    """Run ``rounds`` rounds of the plain loop and zoo's fit, each on a fresh task and its
    batches, alternating which goes first, and print steps/s of each, best-of and median, and
    their ratio (zoo / plain; 1.0 means no overhead)."""
    rates: dict[str, list[float]] = {"plain": [], "zoo": []}
    for r in range(rounds):
        for name in ("plain", "zoo") if r % 2 == 0 else ("zoo", "plain"):
            task = build()
            batches = batches_for(task)
            with tempfile.TemporaryDirectory() as folder:
                rate = (
                    plain_loop(task, batches)
                    if name == "plain"
                    else zoo_loop(task, batches, Path(folder))
                )
            rates[name].append(rate)
            print(f"round {r}: {name:5s} {rate:7.3f} steps/s")
    best = {k: max(v) for k, v in rates.items()}
    print(f"plain loop: {best['plain']:.3f} steps/s  ({1000 / best['plain']:.1f} ms/step)")
    print(f"zoo fit   : {best['zoo']:.3f} steps/s  ({1000 / best['zoo']:.1f} ms/step)")
    median = {k: statistics.median(v) for k, v in rates.items()}
    print(
        f"ratio zoo / plain: {best['zoo'] / best['plain']:.3f} (best of {rounds} rounds "
        f"each), {median['zoo'] / median['plain']:.3f} (medians {median['zoo']:.3f} / "
        f"{median['plain']:.3f} steps/s)"
    )


if __name__ == "__main__":
    main()
