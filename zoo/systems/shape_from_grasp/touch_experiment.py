"""``zoo touches CKPT``: shape estimates after 1 to T touches, the next touch chosen by the
active, the contact or the random policy (:mod:`zoo.systems.shape_from_grasp.active_touch`),
beside retrieval fed the same contacts.

For each evaluated shape of each split, and each policy:

1. touch 1 is a candidate drawn at random from the shape's key (the same for every policy);
2. each touch is executed on the true shape (:func:`zoo.geometry.execute_touch`), which gives
   its contacts and the free space its fingers swept;
3. after touch ``k`` the model estimates the shape from the union of the ``k`` touches
   (:mod:`zoo.systems.shape_from_grasp.touches`; one sample, at the model's temperature, refined
   when the checkpoint's ``refine_steps`` > 0, when the unrefined sample is scored beside it as
   ``model_unrefined``) and the nearest training shape by contact fit is retrieved from the same
   contacts; each is scored by IoU and Chamfer distance against the true shape;
4. the next touch: ``active`` draws ``samples`` latents, decodes them at every candidate's
   swept points and takes the untaken candidate of largest mean ``p (1 - p)``; ``contact``
   the one of largest mean ``p`` (from the same samples where the touches so far are the
   same); ``random`` takes an untaken candidate at random; ``oracle`` (on the first ``oracle_shapes`` shapes
   only) executes every untaken candidate on the true shape and takes the one whose estimate
   has the highest IoU against it, which bounds what any policy could gain with this model.

Beside the model and retrieval, each touch also scores ``retrieval_vae``, the retrieved
training shape's own VAE reconstruction (retrieval bound by the model's decoder), and each
shape once its ``vae_recon``: the VAE's reconstruction of the true shape, the ceiling of any
estimate the decoder makes (policy ``ceiling``, touches 0, in the record).

Written: ``touches.json`` (every value, with paired bootstrap intervals on IoU of each sampled
policy's model estimate minus random, minus retrieval and retrieval through the VAE, minus the
ceiling, minus itself after 2 touches, ``contact`` minus ``active``, minus the oracle and,
refining, minus the unrefined sample), ``touches_table.md`` / ``.csv`` and
``touches.png`` (IoU and Chamfer against the number of touches).
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from zoo.checkpoint import load as load_checkpoint
from zoo.checkpoint import recipe_datamodule
from zoo.data.cache import parallel_map
from zoo.data.split_data import REPORTED_SPLITS
from zoo.errors import UsageError
from zoo.metrics import OccupancyIoU, paired_bootstrap
from zoo.models.multires import base_resolution_for, decode_grid_multires
from zoo.models.vae import decode_grid, encode_shapes
from zoo.pooled import mean_and_sd, pooled_interval
from zoo.systems.shape_from_grasp import LatentFlowTask
from zoo.systems.shape_from_grasp.active_touch import (
    SWEPT_SCORES,
    TouchCandidates,
    choose_touch,
    swept_probability,
    touch_candidates,
)
from zoo.systems.shape_from_grasp.grasp_simulation import Grasp
from zoo.systems.shape_from_grasp.retrieval import ContactRetrieval
from zoo.systems.shape_from_grasp.shape_metrics import ShapeRowMetrics
from zoo.systems.shape_from_grasp.touch_data import ShapeTouches
from zoo.systems.shape_from_grasp.touch_policies import POLICIES, SAMPLED_POLICIES
from zoo.systems.shape_from_grasp.touches import TOUCH_KEYS, touch_keys_read, union_of_touches

#: the estimates scored after each touch: the model's, retrieval's from the same contacts, and
#: the retrieved shape's VAE reconstruction
ESTIMATES = ("model", "retrieval", "retrieval_vae")
#: the shape metrics of the table
METRICS = ("iou", "chamfer")
#: the policy and touch count under which the record holds each shape's VAE reconstruction
CEILING = ("ceiling", 0, "vae_recon")
#: the sample draw the oracle chooses by (the scored estimates use draw 0; the active
#: policy's samples draw 1 to ``samples``)
ORACLE_DRAW = 1_000_000


@dataclass(frozen=True)
class TouchSettings:
    """What ``zoo touches`` runs (its options); ``oracle_shapes``: the first shapes of each
    split on which the oracle policy runs too (0: none; it executes every candidate);
    ``dense``: decode every voxel of the scored grids (:meth:`TouchExperiment.grid`)."""

    touches: int = 5
    samples: int = 24
    shapes: int | None = None
    splits: tuple[str, ...] = REPORTED_SPLITS
    n_directions: int = 16
    n_rolls: int = 4
    seed: int = 0
    oracle_shapes: int = 0
    dense: bool = False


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
        if settings.touches < 1 or settings.samples < 1 or settings.oracle_shapes < 0:
            raise UsageError("--touches and --samples must be at least 1, --oracle-shapes >= 0")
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
        self.retrieval = ContactRetrieval(data.splits["train"].arrays["surface"])
        self._latents: dict[tuple[str, int], torch.Tensor] = {}
        self._reconstructions: dict[int, torch.Tensor] = {}

    # -- one shape --------------------------------------------------------------------------------

    def condition(self, touched: list[Grasp], index: int) -> dict[str, torch.Tensor]:
        batch = touches_batch(touched, self.settings.touches, self.max_contacts, self.free_points)
        batch["index"] = torch.tensor([index])
        return {k: v.to(self.task.device) for k, v in batch.items()}

    def latent(self, split: str, i: int) -> torch.Tensor:
        """The VAE's latent ``(1, D)`` of shape ``i`` of ``split``, encoded when first asked
        for (a run needs its shapes' and the few retrieved training shapes', not a split's)."""
        if (split, i) not in self._latents:
            arrays = self.data.splits[split].arrays
            self._latents[(split, i)] = encode_shapes(
                self.task.vae, arrays["points"][i : i + 1], arrays["occ"][i : i + 1],
                self.task.device,
            )  # fmt: skip
        return self._latents[(split, i)]

    def grid(self, z: torch.Tensor, R: int) -> torch.Tensor:
        """Occupancy probabilities ``(n, R, R, R)`` on the CPU of latents ``z (n, D)``: decoded
        coarse to fine (:func:`~zoo.models.multires.decode_grid_multires` from the base nearest
        16 per side, one voxel of margin around the surface band), or densely with ``dense``.
        The thresholded grids are the dense ones but for a surface piece thinner than a coarse
        voxel (on 128 grids of ``cond_fm_touches`` at 32^3, test estimates and training
        reconstructions, 0.05 voxels a grid differed), at about a third of the dense decode's
        cost."""
        if self.settings.dense:
            return decode_grid(self.task.vae, z, R).cpu()
        base = base_resolution_for(R)
        return decode_grid_multires(self.task.vae, z, R, base, dilation=1).cpu()

    @property
    def estimates(self) -> tuple[str, ...]:
        """The estimates scored after each touch."""
        return ("model", "model_unrefined", *ESTIMATES[1:]) if self.refines else ESTIMATES

    @property
    def refines(self) -> bool:
        return self.task.refine_steps > 0

    def estimate(
        self, batch: dict[str, torch.Tensor], split: str, draw, unrefined: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """Latents ``(n, D)``: one per draw, refined where the checkpoint refines (with
        ``unrefined``, also the samples before refinement). ``batch`` of one item is repeated
        for the draws; a batch of several items takes ``draw`` for each."""
        n = 1 if isinstance(draw, int) else len(draw)
        many = batch if n == 1 else {k: v.expand(n, *v.shape[1:]) for k, v in batch.items()}
        sampled = self.task.generate(many, split=split, draw=draw)
        z = self.task.refine(sampled, many) if self.refines else sampled
        return (z, sampled) if unrefined else z

    def swept(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """:func:`swept_probability` ``(C, N)`` given the touches of ``batch``: the mean
        occupancy of ``samples`` draws at every candidate's swept points, which both sampled
        policies score."""
        z = self.estimate(batch, split, torch.arange(1, self.settings.samples + 1))
        return swept_probability(self.task.vae.decode, z, self.candidates)

    def oracle_scores(
        self,
        touched: list[Grasp],
        taken: list[int],
        shape: ShapeTouches,
        split: str,
        i: int,
        grid: torch.Tensor,
    ) -> torch.Tensor:
        """``(C,)`` the IoU against the true ``grid (1, R, R, R)`` of the estimate after each
        untaken candidate's touch, executed on the true shape (taken ones: -inf). Every
        candidate's estimate draws the same noise, so they differ by the touch alone; it is
        :data:`ORACLE_DRAW`, not the scored estimate's draw 0, so that the oracle's row gains
        by what its touches tell the model and not by picking the candidate whose sample
        happened to land nearest the truth (a best-of-C selection of draw 0)."""
        free = [c for c in range(len(self.candidates)) if c not in taken]
        scores = torch.full((len(self.candidates),), -torch.inf, dtype=torch.float64)
        iou = OccupancyIoU()
        for chunk in np.array_split(np.asarray(free), max(1, len(free) // 16)):
            batches = [self.condition([*touched, shape[int(c)]], i) for c in chunk]
            batch = {k: torch.cat([b[k] for b in batches]) for k in batches[0]}
            z = self.estimate(batch, split, ORACLE_DRAW)
            probs = self.grid(z, grid.shape[-1])
            truth = iou.binary(grid.expand_as(probs).bool())
            scores[torch.from_numpy(chunk)] = iou.per_shape(iou.binary(probs), truth)
        return scores

    def model_estimates(
        self, batch: dict[str, torch.Tensor], split: str, R: int
    ) -> dict[str, torch.Tensor]:
        """The model's estimates (``model``, and refining ``model_unrefined``) from the touches
        of ``batch``, as occupancy probabilities ``(1, R, R, R)`` on the CPU."""
        z, sampled = self.estimate(batch, split, 0, unrefined=True)
        out = {"model": self.grid(z, R)}
        if self.refines:
            out["model_unrefined"] = self.grid(sampled, R)
        return out

    def retrieved_estimates(
        self, batches: list[dict[str, torch.Tensor]], R: int
    ) -> list[dict[str, torch.Tensor]]:
        """``retrieval`` and ``retrieval_vae`` ``(1, R, R, R)`` for each of ``batches`` (one
        query for all: a query's cost is mostly its loop over the training shapes)."""
        contacts = torch.cat([b["contacts"] for b in batches]).cpu().numpy()
        mask = torch.cat([b["contact_mask"] for b in batches]).cpu().numpy()
        nearest = self.retrieval.query(contacts, mask)
        grids = torch.from_numpy(self.data.shape_grids("train", nearest)).float()
        return [
            {
                "retrieval": grids[j : j + 1],
                "retrieval_vae": self.training_reconstruction(int(s), R),
            }
            for j, s in enumerate(nearest)
        ]

    def training_reconstruction(self, s: int, R: int) -> torch.Tensor:
        """The VAE's reconstruction ``(1, R, R, R)`` of training shape ``s``, decoded once
        (retrieval returns the same few shapes again and again)."""
        if s not in self._reconstructions:
            self._reconstructions[s] = self.grid(self.latent("train", s), R)
        return self._reconstructions[s]

    @torch.no_grad()
    def run_shape(self, split: str, i: int, rows: dict) -> dict[str, list[int]]:
        """Every policy's touches of shape ``i`` of ``split``, scored into ``rows``; returns the
        candidates each policy took."""
        data = self.data.splits[split]
        shape = ShapeTouches(data.mesh(i), self.candidates, self.max_contacts, self.free_points)
        grid = torch.from_numpy(data.grid(i))[None].float()
        surface = torch.from_numpy(data.arrays["surface"][i])[None]
        R = grid.shape[-1]
        index = torch.tensor([i])

        def score(key: tuple, probs: torch.Tensor) -> None:
            rows[key].update(probs, grid, surface, surface_seeds=[i], index=index)

        score((split, *CEILING), self.grid(self.latent(split, i), R))
        first = int(
            np.random.default_rng((self.settings.seed, 21, i)).integers(len(self.candidates))
        )
        policies = [*POLICIES, "oracle"] if i < self.settings.oracle_shapes else list(POLICIES)
        taken_by: dict[str, list[int]] = {}
        seen: dict[tuple[int, ...], dict[str, torch.Tensor]] = {}  # touch 1 is every policy's
        swept: dict[tuple[int, ...], torch.Tensor] = {}  # the sampled policies share their p
        mask = torch.from_numpy(self.candidates.sweep_mask)
        for policy in policies:
            rng = np.random.default_rng((self.settings.seed, 22, i))
            touched: list[Grasp] = []
            taken: list[int] = []
            c = first
            for k in range(1, self.settings.touches + 1):
                touched.append(shape[c])
                taken.append(c)
                batch = self.condition(touched, i)
                if tuple(taken) not in seen:
                    seen[tuple(taken)] = {"batch": batch, **self.model_estimates(batch, split, R)}
                if k < self.settings.touches:
                    scores = None
                    if policy == "oracle":
                        scores = self.oracle_scores(touched, taken, shape, split, i, grid)
                    elif policy in SAMPLED_POLICIES:
                        if tuple(taken) not in swept:
                            swept[tuple(taken)] = self.swept(batch, split).cpu()
                        scores = SWEPT_SCORES[policy](swept[tuple(taken)], mask)
                    c = choose_touch(policy, set(taken), len(self.candidates), rng, scores)
            taken_by[policy] = taken
        unions = list(seen)
        retrieved = self.retrieved_estimates([seen[u].pop("batch") for u in unions], R)
        for union, more in zip(unions, retrieved, strict=True):
            seen[union].update(more)
        for policy, taken in taken_by.items():
            for k in range(1, self.settings.touches + 1):
                for name, estimate in seen[tuple(taken[:k])].items():
                    if (split, policy, k, name) in rows:
                        score((split, policy, k, name), estimate)
        return taken_by

    # -- the whole experiment ---------------------------------------------------------------------

    def new_rows(self) -> dict[tuple, ShapeRowMetrics]:
        """An empty row of metrics for every (split, policy, touches, estimate) scored; the
        oracle policy scores the model alone."""
        s = self.settings
        keys = [(split, *CEILING) for split in s.splits]
        keys += [(split, policy, k, name) for split in s.splits for policy in POLICIES
                 for k in range(1, s.touches + 1) for name in self.estimates]  # fmt: skip
        if s.oracle_shapes:
            keys += [(split, "oracle", k, "model") for split in s.splits
                     for k in range(1, s.touches + 1)]  # fmt: skip
        return {key: ShapeRowMetrics(shapes=True, shape_metrics=METRICS) for key in keys}

    def run(self, progress: bool = True, label: str = "") -> dict[str, Any]:
        """Run every split; returns the record written to ``touches.json`` (``label``: what
        the progress bars name besides the split, e.g. which of several checkpoints)."""
        s = self.settings
        rows = self.new_rows()
        counts: dict[str, int] = {}
        for split in s.splits:
            if split not in self.data.splits:
                raise UsageError(f"the checkpoint's data has no {split!r} split")
            n = len(self.data.splits[split])
            n = n if s.shapes is None else min(n, s.shapes)
            counts[split] = n
            desc = f"touches on {split}{label}"
            for i in tqdm(range(n), desc=desc, unit="shape", disable=not progress):
                self.run_shape(split, i, rows)
        return self.record(rows, counts)

    def policy_differences(self, rows: dict, split: str, policy: str) -> list[dict[str, Any]]:
        """The paired IoU differences of ``policy``'s model estimate after each touch on
        ``split``: minus the random policy's, minus retrieval and retrieval through the VAE from
        its own touches, minus the ceiling, minus itself after 2 touches (what touches 3 to T
        add), minus the earlier sampled policies' (``contact`` minus ``active``), minus the
        oracle's on its shapes and, refining, minus its own unrefined samples."""
        s = self.settings
        ceiling = rows[(split, *CEILING)].per_shape("iou")
        earlier = SAMPLED_POLICIES[: SAMPLED_POLICIES.index(policy)]
        out = []
        for k in range(1, s.touches + 1):
            model = rows[(split, policy, k, "model")].per_shape("iou")
            others = [
                ("random", rows[(split, "random", k, "model")].per_shape("iou")),
                ("retrieval", rows[(split, policy, k, "retrieval")].per_shape("iou")),
                ("retrieval_vae", rows[(split, policy, k, "retrieval_vae")].per_shape("iou")),
                ("vae_recon", ceiling),
            ]
            if s.touches >= 2:
                others.append(("touch_2", rows[(split, policy, 2, "model")].per_shape("iou")))
            others += [(o, rows[(split, o, k, "model")].per_shape("iou")) for o in earlier]
            if self.refines:
                unrefined = rows[(split, policy, k, "model_unrefined")].per_shape("iou")
                others.append(("unrefined", unrefined))
            if s.oracle_shapes:
                others.append(("oracle", rows[(split, "oracle", k, "model")].per_shape("iou")))
            for versus, other in others:
                n = min(len(model), len(other))  # the oracle's: the first shapes alone
                mean, low, high = paired_bootstrap(model[:n], other[:n], seed=s.seed)
                out.append({"split": split, "policy": policy, "touches": k, "versus": versus,
                            "shapes": n, "iou": mean, "iou_low": low, "iou_high": high})  # fmt: skip
        return out

    def record(self, rows: dict, counts: dict[str, int]) -> dict[str, Any]:
        s = self.settings
        values: list[dict[str, Any]] = []
        for (split, policy, k, name), row in rows.items():
            computed = row.compute()
            values.append({"split": split, "policy": policy, "touches": k, "estimate": name,
                           **{m: computed[m] for m in METRICS}})  # fmt: skip
        differences = []
        for split in s.splits:
            for policy in SAMPLED_POLICIES:
                differences += self.policy_differences(rows, split, policy)
        per_shape = {_row_key(key): row.per_shape("iou").round(6).tolist()
                     for key, row in rows.items() if key[-1] == "model"}  # fmt: skip
        return {
            "settings": asdict(s),
            "shapes": counts,
            "refine_steps": self.task.refine_steps,
            "free_space": self.free_space,
            "estimates": list(self.estimates),
            "values": values,
            "differences": differences,
            "per_shape_iou": per_shape,
        }


def _row_key(key: tuple) -> str:
    """``split/policy/touches/estimate``: a row's name in the record's ``per_shape_iou``."""
    return "/".join(map(str, key))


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


#: the table's label of each comparison of a sampled policy's model estimate
_VERSUS = {
    "random": "random policy",
    "retrieval": "retrieval (its touches)",
    "retrieval_vae": "retrieval through the VAE (its touches)",
    "vae_recon": "the VAE's reconstruction (the ceiling)",
    "touch_2": "itself after 2 touches",
    "active": "active policy",
    "oracle": "oracle policy (its shapes)",
    "unrefined": "its samples before refinement",
    "earlier": "the --versus run's model (same policy)",
}


def touch_table_markdown(record: dict[str, Any]) -> str:
    """One table per split: a row per policy and estimate, IoU and Chamfer after each touch
    (the ceiling's row the same in every column); then each sampled policy's model estimate
    minus each other row on IoU with its paired interval."""
    touches = record["settings"]["touches"]
    ks = range(1, touches + 1)
    made = [f"`{record[key]}`" for key in ("command", "then") if record.get(key)]
    lines = [f"Made by {', then '.join(made)}", ""] if made else []
    if record.get("versus"):
        lines += [f"The `--versus` run: `{record['versus']['command']}`", ""]
    if record.get("seeds", 1) > 1:
        lines += [f"Each value is the mean ± sd over {record['seeds']} seeds (checkpoints); each "
                  "difference the seeds' mean with their pooled 95 % interval.", ""]  # fmt: skip
    rows = list(dict.fromkeys((v["policy"], v["estimate"]) for v in record["values"]))
    for split, n in record["shapes"].items():
        lines += [f"### {split} ({n} shapes)", "",
                  "| policy | estimate | " + " | ".join(f"IoU {k}" for k in ks)
                  + " | " + " | ".join(f"CD {k}" for k in ks) + " |",
                  "|---|---|" + "---|" * (2 * touches)]  # fmt: skip
        for policy, name in rows:
            cells = {v["touches"]: v for v in record["values"]
                     if (v["split"], v["policy"], v["estimate"]) == (split, policy, name)}  # fmt: skip
            if not cells:
                continue
            at = {k: cells.get(k, cells.get(0)) for k in ks}  # the ceiling: touches 0
            iou = " | ".join(_cell(at[k], "iou", 3) for k in ks)
            cd = " | ".join(_cell(at[k], "chamfer", 4) for k in ks)
            lines.append(f"| {policy} | {name} | {iou} | {cd} |")
        lines += ["", "| model, policy | minus | shapes | " + " | ".join(f"IoU {k}" for k in ks)
                  + " |", "|---|---|---|" + "---|" * touches]  # fmt: skip
        pairs = dict.fromkeys((d["policy"], d["versus"]) for d in record["differences"])
        for policy, versus in pairs:
            cells = {d["touches"]: d for d in record["differences"]
                     if (d["split"], d["policy"], d["versus"]) == (split, policy, versus)}  # fmt: skip
            text = " | ".join(
                f"{cells[k]['iou']:+.3f} [{cells[k]['iou_low']:+.3f}, {cells[k]['iou_high']:+.3f}]"
                for k in ks
            )
            lines.append(f"| {policy} | {_VERSUS[versus]} | {cells[1]['shapes']} | {text} |")
        lines.append("")
    return "\n".join(lines)


def _cell(value: dict[str, Any], metric: str, digits: int) -> str:
    """``value[metric]``, with ``± sd`` over seeds where the value pools several."""
    text = f"{value[metric]:.{digits}f}"
    sd = value.get(f"{metric}_sd")
    return text if sd is None else f"{text} ± {sd:.{digits}f}"


#: what a pooled record keeps of each seed's record under ``runs`` alone
_PER_RUN = ("values", "differences", "checkpoint", "per_shape_iou")


def pool_records(records: list[dict[str, Any]]) -> dict[str, Any]:
    """One record from several checkpoints' (seeds') records of the same experiment: each value
    the mean over the seeds with its standard deviation (``iou_sd``, ``chamfer_sd``) and each
    paired difference the seeds' mean with their pooled interval
    (:func:`zoo.pooled.pooled_interval`); ``seeds`` the count and ``runs`` every record.

    Raises:
        UsageError: the records ran different settings or shapes.
    """
    first = records[0]
    for other in records[1:]:
        if (other["settings"], other["shapes"]) != (first["settings"], first["shapes"]):
            raise UsageError("the checkpoints' touch experiments ran different settings")
    pooled_values = []
    for seeds in _by_row(records, "values", ("split", "policy", "touches", "estimate")):
        cell = {f: seeds[0][f] for f in ("split", "policy", "touches", "estimate")}
        for m in METRICS:
            cell[m], cell[f"{m}_sd"] = mean_and_sd([v[m] for v in seeds])
        pooled_values.append(cell)
    pooled_differences = []
    for seeds in _by_row(records, "differences", ("split", "policy", "versus", "touches")):
        mean, low, high = pooled_interval(
            *([d[f] for d in seeds] for f in ("iou", "iou_low", "iou_high"))
        )
        cell = {f: seeds[0][f] for f in ("split", "policy", "touches", "versus", "shapes")}
        pooled_differences.append({**cell, "iou": mean, "iou_low": low, "iou_high": high})
    shared = {k: v for k, v in first.items() if k not in _PER_RUN}
    return {**shared, "seeds": len(records), "values": pooled_values,
            "differences": pooled_differences, "runs": records}  # fmt: skip


def read_record(path: Path, option: str) -> dict[str, Any]:
    """The ``touches.json`` at ``path``, given as the command line's ``option``.

    Raises:
        UsageError: it cannot be read as JSON.
    """
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise UsageError(f"{option} {path}: not a touches.json ({exc})") from exc


def read_versus(path: Path, seeds: int, settings: TouchSettings) -> dict[str, Any]:
    """The record of ``path`` (an earlier ``touches.json``), checked before anything runs: it
    holds ``seeds`` seeds that ran ``settings`` (the oracle's shapes aside: they add rows, and
    change none), with their per-shape IoU, on at least this run's shapes (a split's first
    shapes: an earlier run on all of them pairs with one on the first 50).

    Raises:
        UsageError: it does not.
    """
    earlier = read_record(path, "--versus")
    runs = earlier.get("runs", [earlier])
    if len(runs) != seeds:
        raise UsageError(f"--versus holds {len(runs)} seeds, this run {seeds}: give as many")

    def policies_settings(values: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in values.items() if k not in ("oracle_shapes", "shapes")}

    wanted = policies_settings(json.loads(json.dumps(asdict(settings))))
    if any(policies_settings(run.get("settings", {})) != wanted for run in runs):
        raise UsageError("--versus ran other touch settings: run it with this run's options")
    theirs = {run.get("settings", {}).get("shapes") for run in runs}
    if any(n is not None and (settings.shapes is None or n < settings.shapes) for n in theirs):
        raise UsageError(
            f"--versus scored the first {min(n for n in theirs if n is not None)} shapes of each "
            f"split, this run {settings.shapes or 'all'}: it needs at least this run's shapes"
        )
    if any("per_shape_iou" not in run for run in runs):
        raise UsageError("--versus has no per-shape IoU: make it again with this zoo")
    return earlier


def versus_differences(records: list[dict[str, Any]], earlier: dict[str, Any]) -> list[dict]:
    """The paired IoU differences of each policy's model estimate after each touch, these
    ``records`` (one a seed) minus ``earlier``'s (:func:`read_versus`: another model's run with
    the same settings on these shapes or more, its seeds in the same order; each split's first
    shapes are paired), per seed over the shapes, pooled over the seeds
    (:func:`zoo.pooled.pooled_interval`); ``versus`` is ``"earlier"``.

    Raises:
        UsageError: the earlier runs scored fewer shapes of a split, or lack one.
    """
    theirs = earlier.get("runs", [earlier])
    for mine, other in zip(records, theirs, strict=True):
        if any(other["shapes"].get(split, 0) < n for split, n in mine["shapes"].items()):
            raise UsageError(
                f"--versus scored {other['shapes']} shapes, this run {mine['shapes']}: it "
                "needs at least this run's shapes of every split"
            )
    out = []
    for key in records[0]["per_shape_iou"]:
        split, policy, k, _ = key.split("/")
        if policy not in POLICIES or key not in theirs[0]["per_shape_iou"]:
            continue
        n = records[0]["shapes"][split]
        per_seed = [paired_bootstrap(np.asarray(mine["per_shape_iou"][key]),
                                     np.asarray(other["per_shape_iou"][key][:n]), seed=i)
                    for i, (mine, other) in enumerate(zip(records, theirs, strict=True))]  # fmt: skip
        mean, low, high = pooled_interval(*zip(*per_seed, strict=True))
        out.append({"split": split, "policy": policy, "touches": int(k), "versus": "earlier",
                    "shapes": n, "iou": mean, "iou_low": low, "iou_high": high})  # fmt: skip
    return out


def add_versus(record_file: Path, versus: Path, out: Path, command: str) -> list[Path]:
    """``zoo touches --record FILE --versus EARLIER``: the run of ``record_file`` (its
    ``touches.json``) written again into ``out`` with :func:`versus_differences` against
    ``versus`` added; ``command`` is named after the run's own command (``Made by `...`,
    then `...```), so that its table says both."""
    record = read_record(record_file, "--record")
    runs = record.get("runs", [record])
    settings = TouchSettings(
        **{**record["settings"], "splits": tuple(record["settings"]["splits"])}
    )
    earlier = read_versus(versus, len(runs), settings)
    record["differences"] = [d for d in record["differences"] if d["versus"] != "earlier"]
    record["differences"] += versus_differences(runs, earlier)
    record["versus"] = {"file": str(versus), "command": earlier.get("command", "")}
    record["then"] = command
    return write_touch_results(record, out)


def _by_row(records: list[dict[str, Any]], part: str, fields: tuple[str, ...]) -> list[list]:
    """The entries of every record's ``part`` (``values`` or ``differences``) grouped by the
    row that ``fields`` name, one entry a seed, in the first record's order."""
    rows: dict[tuple, list[dict[str, Any]]] = {}
    for record in records:
        for entry in record[part]:
            rows.setdefault(tuple(entry[f] for f in fields), []).append(entry)
    return list(rows.values())


def flow_task(checkpoint: Path, task_settings: dict[str, Any]) -> LatentFlowTask:
    """The flow task of ``checkpoint`` with the evaluation ``task_settings``.

    Raises:
        UsageError: the checkpoint is not a flow stage's.
    """
    task = load_checkpoint(checkpoint, task_settings)
    if not isinstance(task, LatentFlowTask):
        raise UsageError(
            f"{checkpoint} is a {task.stage} checkpoint; zoo touches needs a flow checkpoint"
        )
    return task


def checkpoint_record(job: tuple[Path, dict[str, Any], TouchSettings, str]) -> dict[str, Any]:
    """The record of one checkpoint's experiment on its own data; ``job`` is the checkpoint,
    the task settings, the experiment's settings and what its progress bars say besides the
    split (a module-level function, so that :func:`zoo.data.cache.parallel_map` can run it in
    a worker)."""
    checkpoint, task_settings, settings, label = job
    task = flow_task(checkpoint, task_settings)
    data = recipe_datamodule(task)
    data.setup()
    record = TouchExperiment(task, data, settings).run(label=label)
    return {"checkpoint": str(checkpoint), **record}


def run_touch_experiment(
    checkpoints: list[Path],
    task_settings: dict[str, Any],
    settings: TouchSettings,
    out: Path,
    command: str = "",
    versus: Path | None = None,
    workers: int | None = None,
) -> list[Path]:
    """``zoo touches``: the experiment on each flow checkpoint's own data (several: the seeds of
    one recipe, pooled by :func:`pool_records`), its files written into ``out`` (the JSON
    record, the plot, the markdown table; see :func:`write_touch_results`). ``command``, the
    command line that made it, heads the table (``Made by `...` ``). ``versus``: the
    ``touches.json`` of another model's run on the same shapes, which each policy's model
    estimate is compared with (:func:`versus_differences`). ``workers``: processes that run
    the checkpoints side by side (default: one a core, at most one a checkpoint; each loads
    its own data and shows its progress bars, named by the checkpoint's place); the record is
    the same whatever their number.

    Raises:
        UsageError: a checkpoint is not a flow stage's.
    """
    earlier = None if versus is None else read_versus(versus, len(checkpoints), settings)
    for checkpoint in checkpoints:  # a wrong checkpoint fails before any experiment runs
        flow_task(checkpoint, task_settings)
    workers = min(len(checkpoints), workers or os.cpu_count() or 1)
    n = len(checkpoints)
    jobs = [(c, task_settings, settings, f", checkpoint {k + 1} of {n}" * (n > 1))
            for k, c in enumerate(checkpoints)]  # fmt: skip
    records = list(parallel_map(checkpoint_record, jobs, workers, min_jobs=2))
    record = records[0] if len(records) == 1 else pool_records(records)
    if earlier is not None:
        record["differences"] += versus_differences(records, earlier)
        record["versus"] = {"file": str(versus), "command": earlier.get("command", "")}
    if command:
        record["command"] = command
    return write_touch_results(record, out)
