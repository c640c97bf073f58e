# The tactile-exploration paper, Table I, row "4-layer architecture": 4 hidden layers in encoder and decoder.
base: [vae_default.yaml]
description: "Table I: 4-layer architecture"
task:
  vae:
    layers: 4
