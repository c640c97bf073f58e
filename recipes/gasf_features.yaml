# FID's feature network for the Vision2Touch paper's GASF images, where Inception's weights cannot be
# downloaded: a denoising autoencoder of the real training GASF codes (task/code_features);
# its encoder's 64 features are what the tactile recipes' FID compares. Reused by hash by
# every recipe that requires it. About a minute here.
description: GASF code autoencoder, FID's feature network for vision to touch, CPU size
seed: 0
data:
  name: surfaces
  n_materials: 1000
  val_fraction: 0.1
  n_heldout: 100
  image_size: 64
  batch_size: 32
task:
  name: code_features
  # the paper's 5 locations x 15 properties = a 75 x 75 field, seen as it is
  code: {name: gasf, locations: 5, properties: 15, size: 75}
  encoder: {name: code_encoder, channels: [32, 64, 128], features: 64}
  noise: 0.05
  lr: 1.0e-3
trainer:
  max_steps: 560            # 20 epochs of 28 batches
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 10
  log_every_n_steps: 20
logger: wandb
