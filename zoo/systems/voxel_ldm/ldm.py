"""The pre-grasp paper's voxel latent diffusion, ``task/voxel_ldm``: a thin specialisation of the
generic core (:mod:`zoo.tasks.latent_generative`) over the frozen voxel VAE's ``(C, r, r, r)``
latents.

The condition is a class (``class_label``), a text prompt (``text``, ``text_clip``) or
depth+normal views (``image``, ``image_dinov2``), told apart by the conditioner's batch key
(:data:`~zoo.systems.voxel_ldm.evaluation.CONDITION_KINDS`). Evaluation on val and on the held-out
family; the measures of each row are in :mod:`zoo.systems.voxel_ldm.evaluation`. Rows:

=================  =========================================================  ==============
row                what is compared with the real shapes                      splits
=================  =========================================================  ==============
``flow_<kind>``    samples conditioned on the item's class, prompt or views   val (class);
                   at ``guidance_scale`` (``ddpm_text``, ``edm_image``, ...)  both (others)
``uncond``         unconditional samples (guidance scale 0)                   both
``retrieval``      class: a random training shape of the class; text: the     val (class);
                   training shape of the nearest prompt (bag of words);       both (others)
                   image: of the nearest views (pixels); ties: a seeded
                   random choice
``vae_recon``      the VAE's reconstruction of the real shape (the ceiling)   both
=================  =========================================================  ==============

The held-out family has no class to condition on, so a class-conditional model is evaluated
there unconditionally; a prompt or views exist for every shape, but the classifier knows only
the training families (no ``accuracy`` there).
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from zoo.data.split_data import IN_DISTRIBUTION_SPLITS
from zoo.errors import RecipeError, UsageError
from zoo.geometry.meshing import grid_surface_points
from zoo.geometry.prompts import detokenize
from zoo.models.condition import Conditioner
from zoo.models.denoisers import Denoiser
from zoo.models.objectives import Objective
from zoo.models.voxel_vae import VoxelVAE
from zoo.registry import TASKS, Factory
from zoo.systems.voxel_ldm.classifier import VoxelClassifierTask, check_class_count
from zoo.systems.voxel_ldm.evaluation import (
    CONDITION_KINDS,
    RowMeasures,
    VoxelRowMetrics,
    nearest_with_ties,
    prompt_heights,
    view_features,
    word_counts,
)
from zoo.systems.voxel_ldm.vae import (
    VOXEL_DATA_MEMBERS,
    VOXEL_DATA_READS,
    VoxelVAETask,
    check_voxel_data,
)
from zoo.systems.voxel_ldm.views import decode_views, write_view_png
from zoo.tasks.latent_generative import LatentGenerativeTask, Standardize
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.pictures import picture_count
from zoo.tasks.required_stages import RequiredStage

HIGHER_IS_BETTER = {
    "mmd_cd": False,
    "cov_cd": True,
    "1nna_cd": None,  # 0.5 is best: below it the rows sit on their real shapes (vae_recon)
    "accuracy": True,
    "attribute": True,
    "iou": True,
    "chamfer": False,
    "occupancy": None,
}


@TASKS.register("voxel_ldm")
class VoxelLDMTask(LatentGenerativeTask):
    """Latent diffusion of occupancy grids through the frozen ``voxel_vae`` stage (voxel LDM).

    The latents are the VAE's posterior means of the grids, standardised per channel. The
    conditioner makes the model class-, text- or image-conditional (module docstring), and with
    ``p_uncond > 0`` it learns the unconditional model too (classifier-free guidance,
    :mod:`zoo.models.guidance`).

    Args:
        vae: the VAE node (link it: ``${requires.vae.task.vae}``); its weights come from the
            ``vae`` stage.
        denoiser: the denoiser node (``unet``); the task supplies the latent's shape and the
            condition's widths.
        objective: ``flow_matching``, ``ddpm`` or ``edm``.
        conditioner: ``class_label`` (the task supplies ``n_classes``), ``text``,
            ``text_clip``, ``image``, ``image_dinov2``, or ``null``.
        n_classes: the data's classes (its families: 4 for the built-in ones).
        standardize: the latents' standardisation (``channel``, ``element``, ``none``).
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup (:mod:`zoo.tasks.optimizers`).
        sample_steps: sampler steps at evaluation.
        p_uncond: condition dropout of classifier-free guidance (0: no guidance; the recipe
            sets 0.1).
        guidance_scale: the guidance scale of the conditional samples (evaluation-only; the
            recipes set 2).
        eval_shapes: shapes of each split evaluated (``null``: all; generated and real: the
            set metrics' 100 and 100).
        eval_points: points sampled on each surface for the set metrics.
        classifier_stage: the required ``voxel_classifier`` stage that scores the samples
            (``null``: none).
        pictures: after the evaluation, picture this many samples of every class (or of
            the first val shapes' prompts or views), and as many unconditional ones (0: none).
        batch_size: this stage's batch size (``null``: the data node's).
    """

    datamodule_needs = VOXEL_DATA_MEMBERS
    datamodule_reads = VOXEL_DATA_READS

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "eval_points=64",
        "sample_steps=2",
        "denoiser.channels=8",
    )

    stage = "voxel_ldm"
    summary_keys = ("train/loss", "val/loss")
    higher_is_better = HIGHER_IS_BETTER
    frozen = ("vae",)

    def __init__(
        self,
        vae: VoxelVAE,
        denoiser: Factory[Denoiser],
        objective: Objective,
        conditioner: Factory[Conditioner] | None = None,
        n_classes: int = 4,
        standardize: Standardize = "channel",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        sample_steps: int = 50,
        p_uncond: float = 0.0,
        guidance_scale: float = 1.0,
        eval_shapes: int | None = 100,
        eval_points: int = 1024,
        classifier_stage: str | None = "classifier",
        pictures: int | bool = 4,
        batch_size: int | None = None,
    ) -> None:
        if not isinstance(vae, VoxelVAE):
            raise RecipeError(f"task/voxel_ldm needs a vae/voxel, got {type(vae).__name__}")
        super().__init__(
            latent_shape=vae.latent_shape,
            denoiser=denoiser,
            objective=objective,
            conditioner=conditioner,
            conditioner_args={"n_classes": n_classes},
            standardize=standardize,
            lr=lr,
            weight_decay=weight_decay,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            sample_steps=sample_steps,
            batch_size=batch_size,
            p_uncond=p_uncond,
            guidance_scale=guidance_scale,
        )
        if (eval_shapes is not None and eval_shapes < 2) or eval_points < 1:
            raise RecipeError("task.eval_shapes must be >= 2 (or null) and task.eval_points >= 1")
        self.vae = vae.requires_grad_(False).eval()
        self.n_classes = n_classes
        self.eval_shapes = eval_shapes
        self.eval_points = eval_points
        self.classifier_stage = classifier_stage
        self.pictures = picture_count(pictures, 4)
        #: the classifier stage's task (not a submodule: its weights stay in its own run)
        self.scorers: dict[str, Any] = {}
        #: the class of each label (the data's families) and those seen in training, saved
        #: with the checkpoint
        self.class_names: list[str] = []
        self.trained_classes: list[str] = []
        self._train_by_class: dict[int, np.ndarray] | None = None
        self._train_features: torch.Tensor | None = None
        if self.conditional and self.condition_kind is None:
            raise RecipeError(
                f"task/voxel_ldm reads a class, a prompt or views; the conditioner reads "
                f"{list(self.conditioner.batch_keys)} (give one reading one of "
                f"{', '.join(CONDITION_KINDS)})"
            )

    # -- stages -----------------------------------------------------------------------------------

    def check_compatible(self, datamodule: object) -> None:
        check_voxel_data(datamodule, "voxel_ldm", self.vae.resolution)
        reads = {"text": "prompts", "image": "views"}.get(self.condition_kind or "")
        if reads and not hasattr(type(datamodule), reads):
            raise RecipeError(
                f"task/voxel_ldm with a {self.condition_kind} conditioner reads {reads}() of the "
                f"data (datamodule/voxels); the data node's {type(datamodule).__name__} lacks it"
            )

    def required_stages(self) -> list[RequiredStage]:
        """The voxel VAE (stage ``vae``, frozen), the compared stages, and the classifier that
        scores generated shapes (``classifier_stage``), needed again by each evaluation."""
        rows = [
            RequiredStage(
                "vae", VoxelVAETask, "weights", into="vae", prefix="vae.",
                missing="add `requires: {vae: <voxel_vae recipe>}` (recipes/voxel_vae.yaml)",
            ),
            *super().required_stages(),
        ]  # fmt: skip
        if self.classifier_stage:
            rows.append(
                RequiredStage(
                    self.classifier_stage, VoxelClassifierTask, "task", into="scorers",
                    key="classifier", evaluation=True,
                    missing="add `requires: {classifier: voxel_classifier.yaml}` or set "
                    "task.classifier_stage: null",
                )
            )  # fmt: skip
        return rows

    # -- latents ----------------------------------------------------------------------------------

    @property
    def voxel_data(self) -> Any:
        return self.datamodule

    @property
    def condition_kind(self) -> str | None:
        """``"class"``, ``"text"`` or ``"image"`` by the conditioner's batch key; ``None`` for an
        unconditional model (or a conditioner of none of them)."""
        if self.conditioner is None:
            return None
        kinds = [CONDITION_KINDS[k] for k in self.conditioner.batch_keys if k in CONDITION_KINDS]
        return kinds[0] if len(kinds) == 1 else None

    @property
    def chosen_views(self) -> tuple[int, ...]:
        """The data's views an image conditioner reads (its ``views``; ``(0,)`` otherwise)."""
        return tuple(getattr(self.conditioner, "views", (0,)))

    def on_fit_start(self) -> None:
        if self.condition_kind == "class":
            check_class_count(self.voxel_data, self.n_classes)
        self.class_names = list(self.voxel_data.families)
        trained = sorted(set(self.voxel_data.labels("train").tolist()))
        self.trained_classes = [self.class_names[i] for i in trained]
        super().on_fit_start()

    def checkpoint_extras(self) -> dict[str, Any]:
        return {"class_names": self.class_names, "trained_classes": self.trained_classes}

    def restore_extras(self, extras: Mapping[str, Any]) -> None:
        self.class_names = list(extras.get("class_names", []))
        self.trained_classes = list(extras.get("trained_classes", self.class_names))

    def class_index(self, name: str) -> int:
        """The label of the trained class ``name``; the error lists the trained classes."""
        if name not in self.trained_classes:
            unknown = "held out of training" if name in self.class_names else "unknown"
            raise UsageError(
                f"class {name!r} is {unknown}; this model's classes: "
                f"{', '.join(self.trained_classes)}"
            )
        return self.class_names.index(name)

    @torch.no_grad()
    def encode_grids(self, grids: np.ndarray | torch.Tensor, chunk: int = 64) -> torch.Tensor:
        """The VAE's posterior means ``(N, C, r, r, r)`` of grids ``(N, R, R, R)``."""
        grids = torch.as_tensor(grids)
        parts = [
            self.vae.encode(grids[i : i + chunk].to(self.device))[0]
            for i in range(0, len(grids), chunk)
        ]
        return torch.cat(parts) if parts else torch.zeros(0, *self.latent_shape)

    @torch.no_grad()
    def decode_latents(self, z: torch.Tensor, chunk: int = 64) -> torch.Tensor:
        """Occupancy probabilities ``(N, R, R, R)`` of latents ``(N, C, r, r, r)``."""
        return torch.cat(
            [torch.sigmoid(self.vae.decode(z[i : i + chunk])) for i in range(0, len(z), chunk)]
        )

    def encode_split(self, split: str) -> torch.Tensor:
        return self.encode_grids(self.voxel_data.grids(split))

    # -- evaluation -------------------------------------------------------------------------------

    @property
    def row_name(self) -> str:
        """``<objective>_<kind>`` of the conditional model (``flow_class``, ``ddpm_text``,
        ``edm_image``, ...), ``<objective>_uncond`` for an unconditional one."""
        return f"{self.objective.row_label}_{self.condition_kind or 'uncond'}"

    @property
    def has_unconditional_row(self) -> bool:
        return self.conditional and self.null is not None

    def split_rows(self, split: str) -> dict[str, RowMeasures]:
        """The rows of ``split``, each with its measures (:mod:`.evaluation`)."""
        kind = self.condition_kind
        # the classifier and the class condition know only the training families
        known = split in IN_DISTRIBUTION_SPLITS
        scored = "classifier" in self.scorers and known  # use_evaluation_requirements
        conditioned = kind is not None and (kind != "class" or known)
        text, image = kind == "text", kind == "image"

        def measures(accuracy: bool) -> RowMeasures:
            return RowMeasures(accuracy=accuracy and scored, attribute=text, paired=image)

        rows: dict[str, RowMeasures] = {}
        if conditioned or not self.conditional:
            rows[self.row_name] = measures(conditioned)
        if self.has_unconditional_row:
            rows["uncond"] = measures(False)
        if conditioned:
            rows["retrieval"] = measures(True)
        rows["vae_recon"] = measures(True)
        return rows

    def eval_rows(self) -> list[str]:
        return list(self.split_rows("val"))

    def split_eval_rows(self, split: str) -> list[str]:
        return list(self.split_rows(split))

    def new_metric_row(self, split: str, row: str) -> nn.Module:
        return VoxelRowMetrics(self.split_rows(split)[row])

    def on_test_epoch_start(self) -> None:
        super().on_test_epoch_start()
        for scorer in self.scorers.values():
            scorer.to(self.device)
        self._train_by_class = None
        self._train_features = None

    def clouds(self, grids: torch.Tensor, seeds: Sequence[int]) -> torch.Tensor:
        """Surface clouds ``(B, eval_points, 3)`` of grids ``(B, R, R, R)`` (probabilities or
        bools), item ``i``'s samples seeded by ``seeds[i]``."""
        points = [
            grid_surface_points(g, self.eval_points, int(s))
            for g, s in zip(grids.float().cpu().numpy(), seeds, strict=True)
        ]
        return torch.from_numpy(np.stack(points)).to(self.device)

    def _correct(self, grids: torch.Tensor, labels: torch.Tensor) -> torch.Tensor | None:
        classifier = self.scorers.get("classifier")
        if classifier is None:
            return None
        return classifier.net(grids).argmax(dim=1) == labels

    def _retrieved(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """For each item the training grid of the retrieval baseline (module docstring), its
        random choice from the item's own key."""
        if self.condition_kind == "class":
            return self._retrieved_of_class(batch, split)
        u = self.item_random(batch, split, "retrieval").rand((len(batch["index"]),))
        if self.condition_kind == "text":
            if self._train_features is None:
                self._train_features = word_counts(self.voxel_data.prompts("train"))  # (N, P, W)
            query = word_counts(batch["prompt"])  # (B, W)
            distances = torch.cdist(query, self._train_features.flatten(0, 1), p=1)
            distances = distances.reshape(len(query), -1, self._train_features.shape[1]).amin(2)
        else:
            chosen = self.chosen_views
            if self._train_features is None:
                encoded = self.voxel_data.views("train")
                self._train_features = torch.cat(
                    [
                        view_features(decode_views(encoded[i : i + 256]), chosen)
                        for i in range(0, len(encoded), 256)
                    ]
                )
            distances = torch.cdist(
                view_features(batch["views"].cpu(), chosen), self._train_features
            )
        picks = nearest_with_ties(distances, u.cpu()).tolist()
        return torch.from_numpy(self.voxel_data.grids("train", picks)).to(self.device)

    def _retrieved_of_class(self, batch: dict[str, torch.Tensor], split: str) -> torch.Tensor:
        """For each item a random training grid of its class, from the item's own key."""
        data = self.voxel_data
        if self._train_by_class is None:
            labels = data.labels("train")
            self._train_by_class = {int(c): np.flatnonzero(labels == c) for c in np.unique(labels)}
        rng = self.item_random(batch, split, "retrieval")
        picks = []
        for label, u in zip(
            batch["family"].tolist(), rng.rand((len(batch["family"]),)).tolist(), strict=True
        ):
            pool = self._train_by_class.get(int(label))
            if pool is None:
                raise RecipeError(
                    f"no training shape of class {data.families[label]!r} to retrieve"
                )
            picks.append(int(pool[min(int(u * len(pool)), len(pool) - 1)]))
        return torch.from_numpy(data.grids("train", picks)).to(self.device)

    @torch.no_grad()
    def test_step(
        self, batch: dict[str, torch.Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        split = self.eval_split(dataloader_idx)
        if self.eval_shapes is not None:  # the first eval_shapes shapes of the split
            keep = batch["index"] < self.eval_shapes
            if not bool(keep.any()):
                return
            batch = {k: v[keep] for k, v in batch.items()}
        real = batch["grid"]
        labels = batch["family"].long()
        seeds = self.item_random(batch, split, "surface").seeds
        real_clouds = self.clouds(real, seeds)
        rows = self.split_rows(split)
        heights = prompt_heights(batch["prompt"]) if self.condition_kind == "text" else None

        def record(row: str, probs: torch.Tensor) -> None:
            grids = probs >= 0.5  # every cloud from a 0/1 grid, as the real ones
            correct = self._correct(grids, labels) if rows[row].accuracy else None
            self.metric_row(split, row).update(
                self.clouds(grids, seeds), real_clouds, grids, real, correct, heights
            )

        if self.row_name in rows:
            record(self.row_name, self.decode_latents(self.generate(batch, split=split)))
        if "uncond" in rows:
            z = self.generate(batch, split=split, guidance=0.0)
            record("uncond", self.decode_latents(z))
        if "retrieval" in rows:
            record("retrieval", self._retrieved(batch, split).float())
        record("vae_recon", self.decode_latents(self.encode_grids(real)))

    def draw_pictures(self, folder: Path) -> dict[str, list[Path]]:
        """Samples of every trained class, or of the first val shapes' prompts or views (beside
        the shape the views show; the views also as PNG files that ``zoo sample --image``
        reads), and unconditional ones."""
        from zoo.systems.voxel_ldm.voxel_grids import plot_grid_rows

        data = self.voxel_data
        kind = self.condition_kind
        per_row = self.pictures
        rows: dict[str, list[np.ndarray]] = {}
        titles = None
        if kind == "class":
            for label in sorted(set(data.labels("train").tolist())):
                condition = {"family": torch.tensor([label])}
                rows[data.families[label]] = list(sample_grids(self, per_row, condition))
        elif kind is not None:
            shown = self.eval_split(0)  # the first reported split (test)
            shapes = data.dataset(shown)
            for i in range(min(per_row, len(shapes))):
                item = shapes[i]
                condition = {key: item[key][None] for key in self.conditioner.batch_keys}
                samples = list(sample_grids(self, per_row - (kind == "image"), condition))
                if kind == "text":
                    prompt = detokenize(item["prompt"])
                    rows["\n".join(textwrap.wrap(f"{i}: {prompt}", 22))] = samples
                else:
                    rows[f"{shown} shape {i}"] = [item["grid"].numpy(), *samples]
                    for view in self.chosen_views:  # zoo sample --image
                        write_view_png(
                            item["views"][view].numpy(), folder / f"{shown}_{i}_view{view}.png"
                        )
                    titles = ["the views' shape", *(f"sample {j}" for j in range(per_row - 1))]
        if not self.conditional or self.null is not None:
            rows["unconditional"] = list(sample_grids(self, per_row))
        path = plot_grid_rows(
            rows, folder / "voxel_ldm_samples.png", titles=titles,
            title=f"{self.row_name} samples, guidance scale {self.guidance_scale:g}",
        )  # fmt: skip
        return {"samples": [path]}


def placeholder_condition(task: VoxelLDMTask, n: int) -> dict[str, torch.Tensor]:
    """Inputs of the task's conditioner for ``n`` items that unconditional sampling replaces by
    the null condition: class 0, an empty prompt, blank views."""
    from zoo.geometry.prompts import MAX_TOKENS, PAD_ID
    from zoo.systems.voxel_ldm.views import VIEW_RESOLUTION

    kind, device = task.condition_kind, task.device
    if kind == "class":
        return {"family": torch.zeros(n, dtype=torch.long, device=device)}
    if kind == "text":
        return {"prompt": torch.full((n, MAX_TOKENS), PAD_ID, device=device)}
    n_views = max(task.chosen_views) + 1
    r = VIEW_RESOLUTION
    return {"views": torch.zeros(n, n_views, 4, r, r, device=device)}


@torch.no_grad()
def sample_grids(
    task: VoxelLDMTask,
    n: int,
    condition: Mapping[str, torch.Tensor] | None = None,
    guidance: float | None = None,
    steps: int | None = None,
    seed: int = 0,
) -> np.ndarray:
    """``n`` generated occupancy probability grids ``(n, R, R, R)``.

    Args:
        task: the fitted task.
        n: samples.
        condition: the conditioner's inputs for one item, each with a leading axis of 1 (a
            class ``{"family": tensor([2])}``, a prompt ``{"prompt": (1, L)}`` token ids, views
            ``{"views": (1, V, 4, 64, 64)}``), or ``None``: unconditional samples.
        guidance: the guidance scale (``None``: the task's; 0: unconditional).
        steps: sampler steps (``None``: the task's).
        seed: sample ``i`` draws from the key ``(seed, "sample", i)``.
    """
    if condition is None and task.conditional:
        if task.null is None:
            raise RecipeError("this model was trained without p_uncond: give it a condition")
        if guidance not in (None, 0):
            raise ValueError(f"guidance {guidance} needs a condition to guide towards")
        guidance = 0.0
    batch: dict[str, torch.Tensor] = {"index": torch.arange(n, device=task.device)}
    if task.conditional:
        if condition is None:
            batch.update(placeholder_condition(task, n))
        else:
            for key in task.conditioner.batch_keys:
                if key not in condition:
                    raise ValueError(
                        f"this model is conditioned on batch[{key!r}]; the condition lacks it"
                    )
                value = torch.as_tensor(condition[key]).to(task.device)
                batch[key] = value.expand(n, *value.shape[1:])
    if task.condition_kind == "class":
        label = int(batch["family"][0])
        if not 0 <= label < task.n_classes:
            raise ValueError(f"class {label} outside [0, {task.n_classes})")
    z = task.generate(batch, steps=steps, split=f"user-{seed}", guidance=guidance)
    return task.decode_latents(z).cpu().numpy()
