"""``zoo touches CKPT``: shape estimates after 1 to T touches, the next touch chosen by the
active or the random policy (:mod:`zoo.systems.shape_from_grasp.active_touch`), beside retrieval fed
the same contacts.

For each evaluated shape of each split, and each policy:

1. touch 1 is a candidate drawn at random from the shape's key (the same for both policies);
2. each touch is executed on the true shape (:func:`zoo.geometry.execute_touch`), which gives
   its contacts and the free space its fingers swept;
3. after touch ``k`` the model estimates the shape from the union of the ``k`` touches
   (:mod:`zoo.systems.shape_from_grasp.touches`; one sample, at the model's temperature, refined
   when the checkpoint's ``refine_steps`` > 0, when the unrefined sample is scored beside it as
   ``model_unrefined``) and the nearest training shape by contact fit is retrieved from the same
   contacts; each is scored by IoU and Chamfer distance against the true shape;
4. the next touch: ``active`` draws ``samples`` latents, decodes them at every candidate's
   swept points and takes the untaken candidate of largest mean ``p (1 - p)``; ``random``
   takes an untaken candidate at random.

Written: ``touches.json`` (every value, with paired bootstrap intervals of active minus random,
minus retrieval and, refining, minus the unrefined sample on IoU), ``touches_table.md`` / ``.csv`` and ``touches.png`` (IoU and
Chamfer against the number of touches).
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from zoo.checkpoint import load as load_checkpoint
from zoo.checkpoint import recipe_datamodule
from zoo.data.split_data import REPORTED_SPLITS
from zoo.errors import UsageError
from zoo.geometry.occupancy import OccupancyOracle
from zoo.metrics import paired_bootstrap
from zoo.models.vae import decode_grid
from zoo.systems.shape_from_grasp import LatentFlowTask
from zoo.systems.shape_from_grasp.active_touch import (
    POLICIES,
    TouchCandidates,
    candidate_scores,
    choose_touch,
    touch_candidates,
)
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp, execute_touch
from zoo.systems.shape_from_grasp.retrieval import ContactRetrieval
from zoo.systems.shape_from_grasp.shape_metrics import ShapeRowMetrics
from zoo.systems.shape_from_grasp.touches import TOUCH_KEYS, touch_keys_read, union_of_touches

#: the estimates scored after each touch: the model's, and retrieval's from the same contacts
ESTIMATES = ("model", "retrieval")
METRICS = ("iou", "chamfer")


@dataclass(frozen=True)
class TouchSettings:
    """What ``zoo touches`` runs (its options)."""

    touches: int = 5
    samples: int = 24
    shapes: int | None = None
    splits: tuple[str, ...] = REPORTED_SPLITS
    n_directions: int = 16
    n_rolls: int = 4
    seed: int = 0


def empty_touch() -> Grasp:
    """A touch that measured nothing (the hand could not close where it stopped)."""
    zeros = np.zeros((0, 3), np.float32)
    return Grasp(zeros, zeros, np.zeros(0, np.int8), np.zeros((4, 3), np.float32),
                 np.tile(np.eye(3, dtype=np.float32), (4, 1, 1)), np.eye(4, dtype=np.float32),
                 np.zeros(18, np.float32), 0.0)  # fmt: skip


def touches_batch(
    touched: list[Grasp], max_touches: int, max_contacts: int, free_points: int
) -> dict[str, torch.Tensor]:
    """The union of ``touched`` as a batch of one item (:func:`union_of_touches` over
    ``max_touches`` slots of ``max_contacts`` contacts and ``free_points`` free points)."""
    from zoo.systems.shape_from_grasp.grasp_data import pad_grasps

    arrays = pad_grasps(touched, max_touches, max_contacts, free_points)
    grasps = {k: arrays[k][None] for k in TOUCH_KEYS if k in arrays}
    return union_of_touches(grasps, arrays["grasp_mask"][None])


class TouchExperiment:
    """The experiment of the module docstring for one checkpoint and its dataset."""

    def __init__(self, task: LatentFlowTask, data: Any, settings: TouchSettings) -> None:
        keys = touch_keys_read(task.conditioner)
        if keys is None:
            reads = sorted(getattr(task.conditioner, "batch_keys", ())) or "no condition"
            raise UsageError(
                f"zoo touches needs a flow model conditioned on contacts (conditioner/pointnet); "
                f"this one reads {reads}"
            )
        if settings.touches < 1 or settings.samples < 1:
            raise UsageError("--touches and --samples must be at least 1")
        self.task = task.eval()
        self.data = data
        self.settings = settings
        self.free_space = "free_points" in keys
        self.max_contacts = data.settings.max_contacts
        # free space is measured on every touch: the refinement reads it, whatever the model
        self.free_points = data.settings.free_points or 64
        self.candidates: TouchCandidates = touch_candidates(settings.n_directions, settings.n_rolls)
        if settings.touches > len(self.candidates):
            raise UsageError(
                f"--touches {settings.touches} exceeds the {len(self.candidates)} candidates"
            )
        train = data.splits["train"]
        self.retrieval = ContactRetrieval(train.arrays["surface"])

    # -- one shape --------------------------------------------------------------------------------

    def condition(self, touched: list[Grasp], index: int) -> dict[str, torch.Tensor]:
        batch = touches_batch(touched, self.settings.touches, self.max_contacts, self.free_points)
        batch["index"] = torch.tensor([index])
        return {k: v.to(self.task.device) for k, v in batch.items()}

    @property
    def estimates(self) -> tuple[str, ...]:
        """The estimates scored after each touch."""
        return ("model", "model_unrefined", "retrieval") if self.refines else ESTIMATES

    @property
    def refines(self) -> bool:
        return self.task.refine_steps > 0

    def estimate(
        self, batch: dict[str, torch.Tensor], split: str, draw, unrefined: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """Latents ``(n, D)``: one per draw, refined where the checkpoint refines (with
        ``unrefined``, also the samples before refinement)."""
        n = 1 if isinstance(draw, int) else len(draw)
        many = {k: v.expand(n, *v.shape[1:]) for k, v in batch.items()}
        sampled = self.task.generate(many, split=split, draw=draw)
        z = self.task.refine(sampled, many) if self.refines else sampled
        return (z, sampled) if unrefined else z

    def scores(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """:func:`doubt_scores` of every candidate given the touches of ``batch``."""
        z = self.estimate(batch, split, torch.arange(1, self.settings.samples + 1))
        return candidate_scores(self.task.vae.decode, z, self.candidates)

    @torch.no_grad()
    def run_shape(self, split: str, i: int, rows: dict) -> dict[str, list[int]]:
        """Every policy's touches of shape ``i`` of ``split``, scored into ``rows``; returns the
        candidates each policy took."""
        data = self.data.splits[split]
        mesh = data.mesh(i)
        oracle = OccupancyOracle(mesh)
        grid = torch.from_numpy(data.grid(i))[None].float()
        surface = torch.from_numpy(data.arrays["surface"][i])[None]
        R = grid.shape[-1]
        first = int(
            np.random.default_rng((self.settings.seed, 21, i)).integers(len(self.candidates))
        )
        taken_by: dict[str, list[int]] = {}
        for policy in POLICIES:
            rng = np.random.default_rng((self.settings.seed, 22, i))
            touched: list[Grasp] = []
            taken: list[int] = []
            c = first
            for k in range(1, self.settings.touches + 1):
                cand = self.candidates
                grasp = execute_touch(mesh, oracle, cand.rotations[c], cand.positions[c],
                                      cand.joints, max_contacts=self.max_contacts,
                                      n_free=self.free_points)  # fmt: skip
                touched.append(grasp if grasp is not None else empty_touch())
                taken.append(c)
                batch = self.condition(touched, i)
                z, sampled = self.estimate(batch, split, 0, unrefined=True)
                estimates = {"model": decode_grid(self.task.vae, z, R).cpu()}
                if self.refines:
                    estimates["model_unrefined"] = decode_grid(self.task.vae, sampled, R).cpu()
                nearest = self.retrieval.query(
                    batch["contacts"].cpu().numpy(), batch["contact_mask"].cpu().numpy()
                )
                estimates["retrieval"] = torch.from_numpy(
                    self.data.shape_grids("train", nearest)
                ).float()
                index = torch.tensor([i])
                for name, estimate in estimates.items():
                    rows[(split, policy, k, name)].update(
                        estimate, grid, surface, surface_seeds=[i], index=index
                    )
                if k < self.settings.touches:
                    scores = self.scores(batch, split) if policy == "active" else None
                    c = choose_touch(policy, set(taken), len(cand), rng, scores)
            taken_by[policy] = taken
        return taken_by

    # -- the whole experiment ---------------------------------------------------------------------

    def run(self, progress: bool = True) -> dict[str, Any]:
        """Run every split; returns the record written to ``touches.json``."""
        s = self.settings
        rows = {
            (split, policy, k, name): ShapeRowMetrics(shapes=True)
            for split in s.splits
            for policy in POLICIES
            for k in range(1, s.touches + 1)
            for name in self.estimates
        }
        counts: dict[str, int] = {}
        for split in s.splits:
            if split not in self.data.splits:
                raise UsageError(f"the checkpoint's data has no {split!r} split")
            n = len(self.data.splits[split])
            n = n if s.shapes is None else min(n, s.shapes)
            counts[split] = n
            for i in tqdm(range(n), desc=f"touches on {split}", unit="shape", disable=not progress):
                self.run_shape(split, i, rows)
        return self.record(rows, counts)

    def record(self, rows: dict, counts: dict[str, int]) -> dict[str, Any]:
        s = self.settings
        values: list[dict[str, Any]] = []
        for (split, policy, k, name), row in rows.items():
            computed = row.compute()
            values.append({"split": split, "policy": policy, "touches": k, "estimate": name,
                           **{m: computed[m] for m in METRICS}})  # fmt: skip
        differences = []
        for split in s.splits:
            for k in range(1, s.touches + 1):
                active = rows[(split, "active", k, "model")].per_shape("iou")
                others = [
                    ("random", rows[(split, "random", k, "model")]),
                    ("retrieval", rows[(split, "active", k, "retrieval")]),
                ]
                if self.refines:
                    others.append(("unrefined", rows[(split, "active", k, "model_unrefined")]))
                for versus, other in others:
                    mean, low, high = paired_bootstrap(active, other.per_shape("iou"), seed=s.seed)
                    differences.append({"split": split, "touches": k, "versus": versus,
                                        "iou": mean, "iou_low": low, "iou_high": high})  # fmt: skip
        return {
            "settings": asdict(s),
            "shapes": counts,
            "refine_steps": self.task.refine_steps,
            "free_space": self.free_space,
            "estimates": list(self.estimates),
            "values": values,
            "differences": differences,
        }


def write_touch_results(record: dict[str, Any], out: Path) -> list[Path]:
    """``touches.json``, ``touches_table.md``, ``touches_table.csv`` and ``touches.png``."""
    from zoo.systems.shape_from_grasp.touch_plot import plot_touches

    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "touches.json", out / "touches_table.csv", out / "touches_table.md"]
    paths[0].write_text(json.dumps(record, indent=1) + "\n")
    fields = ["split", "policy", "touches", "estimate", *METRICS]
    with paths[1].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows({k: v[k] for k in fields} for v in record["values"])
    paths[2].write_text(touch_table_markdown(record))
    paths.append(plot_touches(record, out / "touches.png"))
    return paths


def touch_table_markdown(record: dict[str, Any]) -> str:
    """One table per split: a row per policy and estimate, IoU and Chamfer after each touch;
    then active minus random and minus retrieval on IoU with their intervals."""
    touches = record["settings"]["touches"]
    lines = [f"Made by `{record['command']}`", ""] if record.get("command") else []
    for split, n in record["shapes"].items():
        lines += [f"### {split} ({n} shapes)", "",
                  "| policy | estimate | " + " | ".join(f"IoU {k}" for k in range(1, touches + 1))
                  + " | " + " | ".join(f"CD {k}" for k in range(1, touches + 1)) + " |",
                  "|---|---|" + "---|" * (2 * touches)]  # fmt: skip
        for policy in POLICIES:
            for name in record.get("estimates", ESTIMATES):
                cells = {v["touches"]: v for v in record["values"]
                         if (v["split"], v["policy"], v["estimate"]) == (split, policy, name)}  # fmt: skip
                iou = " | ".join(f"{cells[k]['iou']:.3f}" for k in range(1, touches + 1))
                cd = " | ".join(f"{cells[k]['chamfer']:.4f}" for k in range(1, touches + 1))
                lines.append(f"| {policy} | {name} | {iou} | {cd} |")
        lines += ["", "| active model minus | " + " | ".join(f"IoU {k}" for k in range(1, touches + 1)) + " |",
                  "|---|" + "---|" * touches]  # fmt: skip
        for versus in dict.fromkeys(d["versus"] for d in record["differences"]):
            cells = {d["touches"]: d for d in record["differences"]
                     if (d["split"], d["versus"]) == (split, versus)}  # fmt: skip
            text = " | ".join(
                f"{cells[k]['iou']:+.3f} [{cells[k]['iou_low']:+.3f}, {cells[k]['iou_high']:+.3f}]"
                for k in range(1, touches + 1)
            )
            label = {"random": "random policy", "retrieval": "retrieval (active touches)",
                     "unrefined": "its samples before refinement"}[versus]  # fmt: skip
            lines.append(f"| {label} | {text} |")
        lines.append("")
    return "\n".join(lines)


def run_touch_experiment(
    checkpoint: Path,
    task_settings: dict[str, Any],
    settings: TouchSettings,
    out: Path,
    command: str = "",
) -> list[Path]:
    """``zoo touches``: the experiment on a flow checkpoint's own data, its files written into
    ``out`` (the JSON record, the plot, the markdown table; see :func:`write_touch_results`).
    ``command``, the command line that made it, heads the table (``Made by `...` ``).

    Raises:
        UsageError: the checkpoint is not a flow stage's.
    """
    task = load_checkpoint(checkpoint, task_settings)
    if not isinstance(task, LatentFlowTask):
        raise UsageError(
            f"{checkpoint} is a {task.stage} checkpoint; zoo touches needs a flow checkpoint"
        )
    data = recipe_datamodule(task)
    data.setup()
    record = TouchExperiment(task, data, settings).run()
    if command:
        record["command"] = command
    return write_touch_results(record, out)
