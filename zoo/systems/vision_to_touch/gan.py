"""The Vision2Touch paper's model, ``task/gasf_gan``: a conditional WGAN-GP that draws the GASF code
image of a surface's 15 tactile properties from its image, the properties read back from the code's
diagonal (Eq. 4).

- **Networks**: a U-Net generator (``generator/unet``) and a PatchGAN critic
  (``discriminator/patchgan``) of (image, code) pairs.
- **Cluster fusion** (Sec. 3.2): the visual-tactile clusters of a required stage
  (``task/vt_clusters``, frozen here) give a material's cluster, whose learned embedding passes
  through 4 residual blocks (:class:`~zoo.models.gan.ClusterFusion`) into the generator's
  bottleneck. Training uses the joint cluster of the image and its properties, which training
  has; evaluation and ``zoo sample`` use the cluster the stage's image head predicts, since no
  tactile data exists there (feeding the joint cluster would leak the answer).
- **Losses** (Eq. 6): the critic minimises ``D(fake) - D(real) + λ GP`` (λ = ``gp_weight``,
  10); the generator ``-D(fake) + α L_fm + β L_est`` (``adversarial``, ``alpha``, ``beta``;
  each term off with ``false`` or 0).
- **Schedule** (manual optimisation): the critic updates on every batch; on every
  ``n_critic``-th batch (the 5th, 10th, ...: ``(global_step + 1) % n_critic == 0``) the
  generator updates after it, on the same batch. One training step is one batch
  (:class:`zoo.callbacks.OneStepPerBatch`): ``max_steps`` counts batches, so the generator takes
  ``max_steps / n_critic`` steps.

The evaluation table has a row for the GAN (``gan``), the training mean and, when the recipe
requires the regression stage (``regressor_channels`` linked from it), the CNN regressor
(``cnn``): the paper's Table 1 in one run.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torchmetrics import MeanMetric
from torchmetrics.regression import R2Score

from zoo.errors import RecipeError
from zoo.models.feature_extractors import FeatureExtractor
from zoo.models.gan import ClusterFusion, Discriminator, Generator
from zoo.models.property_cnn import PropertyCNN
from zoo.models.tactile_codes import TactileCode
from zoo.models.visual_tactile_clusters import VisualTactileClusters
from zoo.registry import TASKS
from zoo.systems.vision_to_touch.clusters import VisualTactileClusterTask
from zoo.systems.vision_to_touch.estimation import TRAIN_MEAN, TactileEstimationTask
from zoo.systems.vision_to_touch.gan_losses import (
    estimation_loss,
    feature_matching_loss,
    gradient_penalty,
    wasserstein_critic_loss,
)
from zoo.systems.vision_to_touch.regression import TactileRegressionTask
from zoo.tasks.lr_schedule import LRSchedule
from zoo.tasks.optimizers import OptimizerSpec
from zoo.tasks.required_stages import RequiredStage

#: where the required stages' checkpoints hold the networks this task reads
CLUSTERS_PREFIX = "model."
REGRESSOR_PREFIX = "net."
CNN = "cnn"


@TASKS.register("gasf_gan")
class GASFGANTask(TactileEstimationTask):
    """The conditional WGAN-GP of vision to touch (module docstring).

    Args:
        code: the tactile code (``${requires.features.task.code}``).
        generator: image -> code image (``generator/unet``).
        critic: (image, code) -> patch scores (``discriminator/patchgan``).
        fid_extractor: FID's features (``${requires.features.task.encoder}``; ``null``: none).
        cluster_fusion: join the predicted cluster's embedding to the bottleneck (needs
            ``requires.clusters``).
        clusters, cluster_channels, cluster_hidden, cluster_sharpness: the cluster stage's
            settings, linked from it (``${requires.clusters.task.clusters}``, ...).
        regressor_channels: the regression stage's CNN widths, linked from it
            (``${requires.regression.task.channels}``), for a ``cnn`` row (``null``: none).
        n_critic: the generator updates on every ``n_critic``-th batch.
        gp_weight: λ of the gradient penalty.
        adversarial: the generator's ``-D(fake)`` term.
        alpha: weight of feature matching ``L_fm`` (0: off).
        beta: weight of the estimation MSE ``L_est`` (0: off).
        lr_generator, lr_critic: Adam learning rates of the optimisers ``generator`` and
            ``critic``.
        betas: Adam's ``(β₁, β₂)`` for both (WGAN-GP's ``(0, 0.9)``).
        lr_schedule: ``constant`` or ``cosine`` (decays to 0 at ``trainer.max_steps``), and
        warmup_steps: steps of its linear warmup, for both optimisers
            (:mod:`zoo.tasks.optimizers`).
        perturbation, pictures, batch_size: as in
            :class:`~zoo.systems.vision_to_touch.estimation.TactileEstimationTask`.
    """

    #: recipe settings of this task at a tiny size (tests, a first try): runs in seconds
    tiny: tuple[str, ...] = (
        "generator.channels=[4,8]",
        "critic.channels=4",
        "critic.layers=1",
        "n_critic=2",
    )
    #: the setting that switches this task's pictures off
    pictures_off = "pictures=0"

    stage = "gan"
    task_name = "gasf_gan"
    row_name = "gan"
    summary_keys = ("train/critic", "train/generator", "val/loss", "val/mean_r2")
    frozen = ("fid_extractor", "clusters", "regressor")

    def __init__(
        self,
        code: TactileCode,
        generator: Generator,
        critic: Discriminator,
        fid_extractor: FeatureExtractor | None = None,
        cluster_fusion: bool = True,
        clusters: int = 8,
        cluster_channels: Sequence[int] = (16, 32, 64),
        cluster_hidden: int = 64,
        cluster_sharpness: float = 30.0,
        regressor_channels: Sequence[int] | None = None,
        n_critic: int = 5,
        gp_weight: float = 10.0,
        adversarial: bool = True,
        alpha: float = 1.0,
        beta: float = 100.0,
        lr_generator: float = 1e-4,
        lr_critic: float = 1e-4,
        betas: Sequence[float] = (0.0, 0.9),
        lr_schedule: LRSchedule = "constant",
        warmup_steps: int = 0,
        perturbation: str = "none",
        pictures: int | bool = 4,
        batch_size: int | None = None,
    ) -> None:
        super().__init__(code, fid_extractor, perturbation, pictures, batch_size)
        if n_critic < 1:
            raise RecipeError(f"task.n_critic must be >= 1, got {n_critic}")
        if not adversarial and alpha == 0 and beta == 0:
            raise RecipeError(
                "task/gasf_gan: every generator term is off; keep adversarial: true or set "
                "alpha or beta above 0"
            )
        self.automatic_optimization = False
        self.generator = generator
        self.critic = critic
        self.fusion = None
        self.clusters = None
        if cluster_fusion:
            self.clusters = (
                VisualTactileClusters(
                    clusters, code.properties, cluster_channels, cluster_hidden, cluster_sharpness
                )
                .requires_grad_(False)
                .eval()
            )
            self.fusion = ClusterFusion(clusters, generator.bottleneck_channels)
        self.regressor = None
        if regressor_channels is not None:
            self.regressor = PropertyCNN(code.properties, regressor_channels,
                                         value_range=code.value_range)  # fmt: skip
            self.regressor.requires_grad_(False).eval()
        self.n_critic = n_critic
        self.gp_weight = gp_weight
        self.adversarial = adversarial
        self.alpha = alpha
        self.beta = beta
        self.set_lr_schedule(lr_schedule, warmup_steps)
        self.lr_generator = lr_generator
        self.lr_critic = lr_critic
        self.betas = tuple(betas)
        self.val_loss = MeanMetric()
        self.val_r2 = R2Score()

    # -- stages -----------------------------------------------------------------------------------

    def required_stages(self) -> list[RequiredStage]:
        """The FID extractor's stage, then the clusters of ``cluster_fusion`` and the CNN
        regressor of ``regressor_channels`` (each frozen, each from its own stage)."""
        rows = super().required_stages()
        if self.clusters is not None:
            rows.append(
                RequiredStage(
                    "clusters", VisualTactileClusterTask, "weights", into="clusters",
                    prefix=CLUSTERS_PREFIX,
                    missing="task.cluster_fusion reads the visual-tactile clusters of their own "
                    "stage: add `requires: {clusters: vt_clusters.yaml}` and link its sizes "
                    "(recipes/vision_to_touch.yaml), or set task.cluster_fusion: false",
                )
            )  # fmt: skip
        if self.regressor is not None:
            rows.append(
                RequiredStage(
                    "regression", TactileRegressionTask, "weights", into="regressor",
                    prefix=REGRESSOR_PREFIX,
                    missing="task.regressor_channels adds the CNN regressor's row: add "
                    "`requires: {regression: tactile_regression.yaml}`, or set "
                    "task.regressor_channels: null",
                )
            )  # fmt: skip
        return rows

    def setup(self, stage: str) -> None:
        """Under DDP, refuse a strategy that expects every parameter to get a gradient in every
        backward pass: the critic's passes leave the generator's without one."""
        super().setup(stage)
        from lightning.pytorch.strategies import DDPStrategy

        strategy = self.trainer.strategy if self._trainer is not None else None
        if (
            stage == "fit"
            and isinstance(strategy, DDPStrategy)
            and not getattr(strategy, "_ddp_kwargs", {}).get("find_unused_parameters", False)
        ):
            raise RecipeError(
                "task/gasf_gan under DDP: the critic's backward passes leave the generator's "
                "parameters without gradients; set trainer.strategy=ddp_find_unused_parameters_true"
            )

    # -- the model --------------------------------------------------------------------------------

    def generate(self, images: torch.Tensor, clusters: torch.Tensor | None = None) -> torch.Tensor:
        """``(B, 3, S, S)`` images -> ``(B, 1, s, s)`` code images, with the cluster fusion of
        ``clusters (B,)`` (``None``: the clusters the image head predicts)."""
        fusion = None
        if self.fusion is not None:
            if clusters is None:
                clusters = self.clusters.predict(images)
            side = self.generator.bottleneck_size(self.code.size)
            fusion = self.fusion(clusters, side)
        return self.generator(images, self.code.size, fusion)

    def estimate(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The properties read from the generated code (each averaged over its locations), and
        the code."""
        codes = self.generate(images)
        return self.code.decode(codes), codes

    def eval_rows(self) -> list[str]:
        return [self.row_name, *([CNN] if self.regressor is not None else []), TRAIN_MEAN]

    def eval_estimates(
        self, images: torch.Tensor, split: str
    ) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        rows = super().eval_estimates(images, split)
        if self.regressor is not None:
            values = self.regressor(images)
            rows[CNN] = (values, self.code.encode_uniform(values))
        return {row: rows[row] for row in self.eval_rows()}

    # -- training ---------------------------------------------------------------------------------

    def train_clusters(self, batch: dict[str, torch.Tensor]) -> torch.Tensor | None:
        """The batch's joint visual-tactile clusters (``None`` without cluster fusion)."""
        if self.clusters is None:
            return None
        with torch.no_grad():
            return self.clusters.assign(batch["image"], batch["target"])

    def generator_updates_at(self, step: int) -> bool:
        """Whether the generator updates on the batch of training step ``step`` (0-based)."""
        return (step + 1) % self.n_critic == 0

    def critic_loss(
        self, images: torch.Tensor, real: torch.Tensor, fake: torch.Tensor
    ) -> torch.Tensor:
        """``D(fake) - D(real) + λ GP``, one ε an item from torch's generator (seeded a step)."""
        scores = self.critic(torch.cat([images, images]), torch.cat([real, fake.detach()]))
        real_scores, fake_scores = scores.chunk(2)
        eps = torch.rand(len(real), device=real.device)
        penalty = gradient_penalty(self.critic, images, real, fake, eps)
        return wasserstein_critic_loss(real_scores, fake_scores) + self.gp_weight * penalty

    def generator_loss(
        self, images: torch.Tensor, real: torch.Tensor, fake: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Each active term of ``-D(fake) + α L_fm + β L_est`` and their weighted sum
        (``loss``)."""
        terms: dict[str, torch.Tensor] = {}
        if self.adversarial or self.alpha > 0:
            fake_features = self.critic.features(images, fake)
            if self.adversarial:
                terms["adversarial"] = -fake_features[-1].mean(dim=(1, 2, 3)).mean()
            if self.alpha > 0:
                with torch.no_grad():
                    real_features = self.critic.features(images, real)
                terms["feature_matching"] = self.alpha * feature_matching_loss(
                    real_features, fake_features
                )
        if self.beta > 0:
            terms["estimation"] = self.beta * estimation_loss(fake, real)
        terms["loss"] = sum(terms.values())
        return terms

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        """One batch: a critic update, then a generator update on every ``n_critic``-th batch.
        Returns the sum of the losses taken (the non-finite-loss guard reads it)."""
        optimizers = self.named_optimizers()
        opt_critic, opt_generator = optimizers["critic"], optimizers["generator"]
        images = batch["image"]
        real = self.code.encode(batch["properties"])
        update_generator = self.generator_updates_at(self.global_step)
        with torch.set_grad_enabled(update_generator):
            fake = self.generate(images, self.train_clusters(batch))
        critic_loss = self.critic_loss(images, real, fake)
        opt_critic.zero_grad(set_to_none=True)
        self.manual_backward(critic_loss)
        opt_critic.step()
        size = len(images)
        self.log("train/critic", critic_loss, on_epoch=True, prog_bar=True, batch_size=size)
        total = critic_loss.detach()
        if update_generator:
            self.critic.requires_grad_(False)  # the generator's loss trains the generator only
            try:
                terms = self.generator_loss(images, real, fake)
                opt_generator.zero_grad(set_to_none=True)
                self.manual_backward(terms["loss"])
                opt_generator.step()
            finally:
                self.critic.requires_grad_(True)
            for name, value in terms.items():
                key = "train/generator" if name == "loss" else f"train/{name}"
                self.log(key, value, on_epoch=True, prog_bar=name == "loss", batch_size=size)
            total = total + terms["loss"].detach()
        self.step_lr_schedules()
        return total

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        """``val/loss``: the code MSE; ``val/mean_r2``: of the properties read back, with the
        predicted clusters (as at test time)."""
        real = self.code.encode(batch["properties"])
        values, codes = self.estimate(batch["image"])
        self.val_loss.update(estimation_loss(codes, real), len(codes))
        self.val_r2.update(values, batch["target"])
        self.log("val/loss", self.val_loss, on_epoch=True)
        self.log("val/mean_r2", self.val_r2, on_epoch=True)

    def optimizer_specs(self) -> list[OptimizerSpec]:
        """Two Adams: ``critic`` over the critic, ``generator`` over the generator and the
        cluster fusion."""
        generator = [*self.generator.parameters()]
        if self.fusion is not None:
            generator += [*self.fusion.parameters()]
        return [
            OptimizerSpec("critic", list(self.critic.parameters()), self.lr_critic,
                          kind="adam", betas=self.betas),
            OptimizerSpec("generator", generator, self.lr_generator, kind="adam",
                          betas=self.betas),
        ]  # fmt: skip
