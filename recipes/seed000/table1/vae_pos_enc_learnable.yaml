# The tactile-exploration paper, Table I, row "pos enc: learnable": the sinusoidal octaves as trained parameters.
base: [vae_default.yaml]
description: "Table I: pos enc: learnable"
task:
  vae:
    encoding: {name: learnable, n_freqs: 6}
