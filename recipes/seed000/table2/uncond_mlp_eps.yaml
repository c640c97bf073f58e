# The tactile-exploration paper, Table II, row "MLP Baseline - eps-pred".
base: [uncond_resmlp_fm.yaml]
description: "Table II: MLP Baseline - eps-pred"
task:
  denoiser: {name: mlp, hidden: 512, layers: 4, time_mode: concat}
  objective: {name: ddpm, prediction: eps, sampler: ddim}
