# The tactile-exploration paper, Table II at the paper's sizes, for a GPU: the VAE of recipes/paper/vae_occupancy.yaml
# (the same hash: fitted once for this and the other paper sweeps), 100,000 steps a row.
# Run: zoo sweep recipes/sweeps/paper/table2_uncond.yaml
# Table: zoo compare recipes/sweeps/paper/table2_uncond.yaml --out table2_uncond_paper
name: table2_uncond_paper
description: "The tactile-exploration paper's Table II: unconditional denoising (the paper's sizes, GPU)"
recipe: ../../seed000/table2/uncond_resmlp_fm.yaml
set:
  requires.vae.task.vae.hidden: 256
  requires.vae.task.encode_points: null
  requires.vae.task.decode_points: null
  requires.vae.task.cross_view: false
  requires.vae.trainer.max_steps: 50000
  requires.vae.trainer.check_val_every_n_epoch: 20
  requires.vae.trainer.val_check_interval: 1.0
  trainer.max_steps: 100000
points:
  - {label: "MLP Baseline - eps-pred", recipe: ../../seed000/table2/uncond_mlp_eps.yaml}
  - {label: "DiT - per latent tokenization", recipe: ../../seed000/table2/uncond_dit_flat_eps.yaml}
  - {label: "DiT - per dim tokenization", recipe: ../../seed000/table2/uncond_dit_per_dim_eps.yaml}
  - {label: "1D UNet - eps-pred", recipe: ../../seed000/table2/uncond_unet1d_eps.yaml}
  - {label: "ResMLP - eps-pred", recipe: ../../seed000/table2/uncond_resmlp_eps.yaml}
  - {label: "ResMLP - v-pred", recipe: ../../seed000/table2/uncond_resmlp_v.yaml}
  - {label: "ResMLP - EDM (sigma_max = 10)", recipe: ../../seed000/table2/uncond_resmlp_edm.yaml}
  - {label: "ResMLP - FM", recipe: ../../seed000/table2/uncond_resmlp_fm.yaml}
  - {label: "ResMLP (FiLM) - FM", recipe: ../../seed000/table2/uncond_resmlp_film_fm.yaml}
  - {label: "ResMLP (FiLM) - FM (h512)", recipe: ../../seed000/table2/uncond_resmlp_film_fm_h512.yaml}
