# The tactile-exploration paper, Table II: unconditional latent denoising, denoisers x objectives, each a recipe of
# recipes/seed000/table2/. Every row uses the main job's VAE (recipes/vae_occupancy.yaml, fitted
# once, reused by hash) and 600 steps at batch 256: about 20 minutes on a 2-core CPU (the 1D UNet row alone 6-12).
# Each row is validated once, at its last step, and generates as many latents as test has shapes
# against the test latents; the ResMLP - FM row at seeds 0, 1 and 2, its spread the scale.
# Run: zoo sweep recipes/sweeps/table2_uncond.yaml
# Table: zoo compare recipes/sweeps/table2_uncond.yaml --out docs/results/table2_uncond_test
# (docs/results/table2_uncond.md is the table before test splits, on val)
description: "The tactile-exploration paper's Table II: unconditional denoising (CPU size)"
recipe: ../seed000/table2/uncond_resmlp_fm.yaml
set:
  trainer.max_steps: 600
points:
  - {label: "MLP Baseline - eps-pred", recipe: ../seed000/table2/uncond_mlp_eps.yaml}
  - {label: "DiT - per latent tokenization", recipe: ../seed000/table2/uncond_dit_flat_eps.yaml}
  - {label: "DiT - per dim tokenization", recipe: ../seed000/table2/uncond_dit_per_dim_eps.yaml}
  - {label: "1D UNet - eps-pred", recipe: ../seed000/table2/uncond_unet1d_eps.yaml}
  - {label: "ResMLP - eps-pred", recipe: ../seed000/table2/uncond_resmlp_eps.yaml}
  - {label: "ResMLP - v-pred", recipe: ../seed000/table2/uncond_resmlp_v.yaml}
  - {label: "ResMLP - EDM (sigma_max = 10)", recipe: ../seed000/table2/uncond_resmlp_edm.yaml}
  - {label: "ResMLP - FM", recipe: ../seed000/table2/uncond_resmlp_fm.yaml, seeds: [0, 1, 2]}
  - {label: "ResMLP (FiLM) - FM", recipe: ../seed000/table2/uncond_resmlp_film_fm.yaml}
  - {label: "ResMLP (FiLM) - FM (h512)", recipe: ../seed000/table2/uncond_resmlp_film_fm_h512.yaml}
