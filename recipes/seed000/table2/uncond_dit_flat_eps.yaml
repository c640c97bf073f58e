# The tactile-exploration paper, Table II, row "DiT - per latent tokenization".
base: [uncond_resmlp_fm.yaml]
description: "Table II: DiT - per latent tokenization"
task:
  denoiser: {name: dit, width: 128, depth: 4, heads: 4, tokens: flat}
  objective: {name: ddpm, prediction: eps, sampler: ddim}
