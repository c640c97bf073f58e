# The tactile-exploration paper, Table I: the VAE variants, each a recipe of recipes/seed000/table1/, at a size that
# runs on a 2-core CPU in about 10 minutes (800 steps a row; data prepared once for all), each
# validated once at its last step and reported on test and ood_test; the default row at seeds
# 0, 1 and 2, its spread the scale of the table's differences.
# Run: zoo sweep recipes/sweeps/table1_vae.yaml
# Table: zoo compare recipes/sweeps/table1_vae.yaml --out docs/results/table1_vae_test
# (docs/results/table1_vae.md is the table before test splits: val, best validated weights)
description: "The tactile-exploration paper's Table I: VAE architecture comparison (CPU size)"
recipe: ../seed000/table1/vae_default.yaml
set:
  trainer.max_steps: 800
points:
  - {label: "pos enc: none", recipe: ../seed000/table1/vae_pos_enc_none.yaml}
  - {label: "pos enc: Fourier", recipe: ../seed000/table1/vae_pos_enc_fourier.yaml}
  - {label: "pos enc: learnable", recipe: ../seed000/table1/vae_pos_enc_learnable.yaml}
  - {label: "bottleneck = 32 (default)", recipe: ../seed000/table1/vae_default.yaml, seeds: [0, 1, 2]}
  - {label: "bottleneck = 64", recipe: ../seed000/table1/vae_bottleneck_64.yaml}
  - {label: "crossview", recipe: ../seed000/table1/vae_crossview.yaml}
  - {label: "4-layer architecture", recipe: ../seed000/table1/vae_4layer.yaml}
