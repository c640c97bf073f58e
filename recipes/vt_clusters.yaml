# The Vision2Touch paper's visual-tactile clusters (Sec. 3.2): Deep Adaptive Clustering of joint embeddings of
# a surface's image and its 15 tactile properties, and an image-only head that predicts the
# cluster where no tactile data exists (test time). The GAN (vision_to_touch.yaml) requires it
# and reuses it by hash. About a minute here; validated once, at the end, so that its best
# checkpoint is its last (a one-cluster collapse would score a head agreement of 1).
description: DAC clusters of joint visual-tactile embeddings and an image head, CPU size
seed: 0
# the GASF features the FID is measured in: one network for every seed (a seed varies the
# models compared, not the instrument that measures them)
requires: {features: {recipe: gasf_features.yaml, seed: 0}}
data: ${requires.features.data}
task:
  name: vt_clusters
  clusters: 8
  channels: [16, 32, 64]
  hidden: 64
  sharpness: 30.0           # the joint logits' scale: DAC's first pairs follow the inputs
  balance: 0.1              # keeps DAC off its one-cluster collapse (0: DAC as published)
  head_weight: 1.0
  lr: 1.0e-3
trainer:
  max_steps: 840            # 30 epochs of 28 batches; DAC's thresholds meet at the end
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 30
  log_every_n_steps: 20
logger: wandb
