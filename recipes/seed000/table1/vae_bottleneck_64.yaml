# The tactile-exploration paper, Table I, row "bottleneck = 64".
base: [vae_default.yaml]
description: "Table I: bottleneck = 64"
task:
  vae:
    latent_dim: 64
