# The Vision2Touch paper's model: a conditional WGAN-GP from a surface's -45° image to the GASF code of its 15
# tactile properties (U-Net generator, PatchGAN critic, gradient penalty, feature matching,
# visual-tactile cluster fusion), the properties read back from the code's diagonal. It prints
# the paper's Table 1: per-property R² and MAE, their means and FID of the GAN, the CNN regressor
# (tactile_regression.yaml, required) and the training mean, on test and on the held-out types'
# test half (ood_test; best.ckpt is chosen on val).
# Stages: surfaces, FID features, clusters, CNN regressor, GAN; from an empty cache in about
# 22 minutes here (the CPU size; recipes/paper/vision_to_touch.yaml is the paper's).
# Table 2: recipes/sweeps/seed002_ablation.yaml (README, "Vision to touch").
description: Vision to touch, conditional GAN of GASF codes with cluster fusion, CPU size
seed: 0
requires:
  # the GASF features the FID is measured in: one network for every seed (a seed varies the
  # models compared, not the instrument that measures them)
  features: {recipe: gasf_features.yaml, seed: 0}
  clusters: vt_clusters.yaml
  regression: tactile_regression.yaml
data: ${requires.features.data}
task:
  name: gasf_gan
  code: ${requires.features.task.code}
  fid_extractor: ${requires.features.task.encoder}
  generator: {name: unet, channels: [16, 32, 64, 128]}
  # 2 stride-2 layers: a 34 x 34 receptive field on the 75 x 75 codes (70 x 70 at the paper size)
  critic: {name: patchgan, channels: 16, layers: 2, norm: instance}
  cluster_fusion: true
  clusters: ${requires.clusters.task.clusters}
  cluster_channels: ${requires.clusters.task.channels}
  cluster_hidden: ${requires.clusters.task.hidden}
  cluster_sharpness: ${requires.clusters.task.sharpness}
  regressor_channels: ${requires.regression.task.channels}
  n_critic: 5
  gp_weight: 10.0
  adversarial: true
  alpha: 1.0
  beta: 100.0
  lr_generator: 2.0e-4
  lr_critic: 2.0e-4
  betas: [0.0, 0.9]
  pictures: 4
trainer:
  max_steps: 2800           # 100 epochs of 28 batches: 560 generator updates
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 20
  log_every_n_steps: 20
logger: wandb
