# The tactile-exploration paper, Table I, row "pos enc: Fourier": random Gaussian Fourier features (Tancik et al.).
base: [vae_default.yaml]
description: "Table I: pos enc: Fourier (random Gaussian features)"
task:
  vae:
    encoding: {name: fourier, n_features: 18, scale: 4.0}
