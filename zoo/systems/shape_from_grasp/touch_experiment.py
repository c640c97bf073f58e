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
   takes an untaken candidate at random; ``oracle`` (on the first ``oracle_shapes`` shapes
   only) executes every untaken candidate on the true shape and takes the one whose estimate
   has the highest IoU against it, which bounds what any policy could gain with this model.

Beside the model and retrieval, each touch also scores ``retrieval_vae``, the retrieved
training shape's own VAE reconstruction (retrieval bound by the model's decoder), and each
shape once its ``vae_recon``: the VAE's reconstruction of the true shape, the ceiling of any
estimate the decoder makes (policy ``ceiling``, touches 0, in the record).

Written: ``touches.json`` (every value, with paired bootstrap intervals of the active model
minus random, minus retrieval, minus retrieval through the VAE, minus the ceiling, minus the
oracle and, refining, minus the unrefined sample on IoU), ``touches_table.md`` / ``.csv`` and
``touches.png`` (IoU and Chamfer against the number of touches).
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tqdm.auto import tqdm

from zoo.checkpoint import load as load_checkpoint
from zoo.checkpoint import recipe_datamodule
from zoo.data.split_data import REPORTED_SPLITS
from zoo.errors import UsageError
from zoo.geometry.occupancy import OccupancyOracle
from zoo.metrics import OccupancyIoU, paired_bootstrap
from zoo.models.vae import decode_grid, encode_shapes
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

if TYPE_CHECKING:
    import trimesh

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
    split on which the oracle policy runs too (0: none; it executes every candidate)."""

    touches: int = 5
    samples: int = 24
    shapes: int | None = None
    splits: tuple[str, ...] = REPORTED_SPLITS
    n_directions: int = 16
    n_rolls: int = 4
    seed: int = 0
    oracle_shapes: int = 0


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


class ShapeTouches:
    """The candidates' touches of one true shape, each executed once, when first asked for
    (every policy and the oracle ask for the same ones)."""

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        candidates: TouchCandidates,
        max_contacts: int,
        free_points: int,
    ) -> None:
        self.mesh, self.oracle = mesh, OccupancyOracle(mesh)
        self.candidates = candidates
        self.max_contacts, self.free_points = max_contacts, free_points
        self._done: dict[int, Grasp] = {}

    def __getitem__(self, c: int) -> Grasp:
        if c not in self._done:
            cand = self.candidates
            grasp = execute_touch(self.mesh, self.oracle, cand.rotations[c], cand.positions[c],
                                  cand.joints, max_contacts=self.max_contacts,
                                  n_free=self.free_points)  # fmt: skip
            self._done[c] = grasp if grasp is not None else empty_touch()
        return self._done[c]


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

    def scores(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """:func:`doubt_scores` of every candidate given the touches of ``batch``."""
        z = self.estimate(batch, split, torch.arange(1, self.settings.samples + 1))
        return candidate_scores(self.task.vae.decode, z, self.candidates)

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
            probs = decode_grid(self.task.vae, z, grid.shape[-1]).cpu()
            truth = iou.binary(grid.expand_as(probs).bool())
            scores[torch.from_numpy(chunk)] = iou.per_shape(iou.binary(probs), truth)
        return scores

    def model_estimates(
        self, batch: dict[str, torch.Tensor], split: str, R: int
    ) -> dict[str, torch.Tensor]:
        """The model's estimates (``model``, and refining ``model_unrefined``) from the touches
        of ``batch``, as occupancy probabilities ``(1, R, R, R)`` on the CPU."""
        z, sampled = self.estimate(batch, split, 0, unrefined=True)
        out = {"model": decode_grid(self.task.vae, z, R).cpu()}
        if self.refines:
            out["model_unrefined"] = decode_grid(self.task.vae, sampled, R).cpu()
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
            self._reconstructions[s] = decode_grid(self.task.vae, self.latent("train", s), R).cpu()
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

        score((split, *CEILING), decode_grid(self.task.vae, self.latent(split, i), R).cpu())
        first = int(
            np.random.default_rng((self.settings.seed, 21, i)).integers(len(self.candidates))
        )
        policies = [*POLICIES, "oracle"] if i < self.settings.oracle_shapes else list(POLICIES)
        taken_by: dict[str, list[int]] = {}
        seen: dict[tuple[int, ...], dict[str, torch.Tensor]] = {}  # touch 1 is every policy's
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
                    if policy == "oracle":
                        scores = self.oracle_scores(touched, taken, shape, split, i, grid)
                    else:
                        scores = self.scores(batch, split) if policy == "active" else None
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

    def run(self, progress: bool = True) -> dict[str, Any]:
        """Run every split; returns the record written to ``touches.json``."""
        s = self.settings
        rows = self.new_rows()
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
            ceiling = rows[(split, *CEILING)].per_shape("iou")
            for k in range(1, s.touches + 1):
                active = rows[(split, "active", k, "model")].per_shape("iou")
                others = [
                    ("random", rows[(split, "random", k, "model")].per_shape("iou")),
                    ("retrieval", rows[(split, "active", k, "retrieval")].per_shape("iou")),
                    ("retrieval_vae", rows[(split, "active", k, "retrieval_vae")].per_shape("iou")),
                    ("vae_recon", ceiling),
                ]
                if self.refines:
                    unrefined = rows[(split, "active", k, "model_unrefined")].per_shape("iou")
                    others.append(("unrefined", unrefined))
                if s.oracle_shapes:
                    others.append(("oracle", rows[(split, "oracle", k, "model")].per_shape("iou")))
                for versus, other in others:
                    n = min(len(active), len(other))  # the oracle's: the first shapes alone
                    mean, low, high = paired_bootstrap(active[:n], other[:n], seed=s.seed)
                    differences.append({"split": split, "touches": k, "versus": versus,
                                        "shapes": n, "iou": mean, "iou_low": low,
                                        "iou_high": high})  # fmt: skip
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


#: the table's label of each comparison of the active model
_VERSUS = {
    "random": "random policy",
    "retrieval": "retrieval (active touches)",
    "retrieval_vae": "retrieval through the VAE (active touches)",
    "vae_recon": "the VAE's reconstruction (the ceiling)",
    "oracle": "oracle policy (its shapes)",
    "unrefined": "its samples before refinement",
}


def touch_table_markdown(record: dict[str, Any]) -> str:
    """One table per split: a row per policy and estimate, IoU and Chamfer after each touch
    (the ceiling's row the same in every column); then the active model minus each other row
    on IoU with its paired interval."""
    touches = record["settings"]["touches"]
    ks = range(1, touches + 1)
    lines = [f"Made by `{record['command']}`", ""] if record.get("command") else []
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
            iou = " | ".join(f"{at[k]['iou']:.3f}" for k in ks)
            cd = " | ".join(f"{at[k]['chamfer']:.4f}" for k in ks)
            lines.append(f"| {policy} | {name} | {iou} | {cd} |")
        lines += ["", "| active model minus | shapes | " + " | ".join(f"IoU {k}" for k in ks)
                  + " |", "|---|---|" + "---|" * touches]  # fmt: skip
        for versus in dict.fromkeys(d["versus"] for d in record["differences"]):
            cells = {d["touches"]: d for d in record["differences"]
                     if (d["split"], d["versus"]) == (split, versus)}  # fmt: skip
            text = " | ".join(
                f"{cells[k]['iou']:+.3f} [{cells[k]['iou_low']:+.3f}, {cells[k]['iou_high']:+.3f}]"
                for k in ks
            )
            shapes = cells[1].get("shapes", n)
            lines.append(f"| {_VERSUS[versus]} | {shapes} | {text} |")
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
