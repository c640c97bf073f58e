# The Vision2Touch paper's FID feature stage at the paper's size: the surfaces rendered at 256² and the 75 × 75
# GASF field up-sampled to 225 × 225 (every cell a 3 × 3 block). Required by the paper-size GAN.
base: [../gasf_features.yaml]
description: GASF code autoencoder, FID's feature network for vision to touch, paper size
data: {image_size: 256}
task:
  code: {size: 225}
