# The tactile-exploration paper, Table I, row "pos enc: none": raw coordinates into the VAE.
base: [vae_default.yaml]
description: "Table I: pos enc: none"
task:
  vae:
    encoding: {name: none}
