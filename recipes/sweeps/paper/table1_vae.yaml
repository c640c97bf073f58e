# The tactile-exploration paper, Table I at the paper's sizes (4 x 256 would be the "4-layer" row; hidden 256, 50,000
# steps), for a GPU.
# Run: zoo sweep recipes/sweeps/paper/table1_vae.yaml
# Table: zoo compare recipes/sweeps/paper/table1_vae.yaml --out table1_vae_paper
name: table1_vae_paper
description: "The tactile-exploration paper's Table I: VAE architecture comparison (the paper's sizes, GPU)"
recipe: ../../seed000/table1/vae_default.yaml
set:
  task.vae.hidden: 256
  trainer.max_steps: 50000
  trainer.check_val_every_n_epoch: 20
points:
  - {label: "pos enc: none", recipe: ../../seed000/table1/vae_pos_enc_none.yaml}
  - {label: "pos enc: Fourier", recipe: ../../seed000/table1/vae_pos_enc_fourier.yaml}
  - {label: "pos enc: learnable", recipe: ../../seed000/table1/vae_pos_enc_learnable.yaml}
  - {label: "bottleneck = 32 (default)", recipe: ../../seed000/table1/vae_default.yaml}
  - {label: "bottleneck = 64", recipe: ../../seed000/table1/vae_bottleneck_64.yaml}
  - {label: "crossview", recipe: ../../seed000/table1/vae_crossview.yaml}
  - {label: "4-layer architecture", recipe: ../../seed000/table1/vae_4layer.yaml}
