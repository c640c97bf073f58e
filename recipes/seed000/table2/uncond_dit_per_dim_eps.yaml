# The tactile-exploration paper, Table II, row "DiT - per dim tokenization".
base: [uncond_resmlp_fm.yaml]
description: "Table II: DiT - per dim tokenization"
task:
  denoiser: {name: dit, width: 128, depth: 4, heads: 4, tokens: per_dim}
  objective: {name: ddpm, prediction: eps, sampler: ddim}
