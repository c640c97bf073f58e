# The Vision2Touch paper's GAN at the paper's size, for a GPU: 256² images, the 75 × 75 GASF field up-sampled
# to 225 × 225, pix2pix's 8-level U-Net (64 to 512 channels) and its 3-layer PatchGAN, whose
# receptive field is 70 × 70. The paper gives no step count; this trains 400 epochs of the 28
# batches. The clusters and the CNN regressor read the same data (the feature stage's, shared by
# name).
base: [../vision_to_touch.yaml]
description: Vision to touch, conditional GAN of GASF codes with cluster fusion, paper size
requires:
  features: gasf_features.yaml
  clusters: ../vt_clusters.yaml
  regression: ../tactile_regression.yaml
task:
  generator: {name: unet, channels: [64, 128, 256, 512, 512, 512, 512, 512]}
  critic: {name: patchgan, channels: 64, layers: 3, norm: instance}
trainer:
  max_steps: 11200
  check_val_every_n_epoch: 50
