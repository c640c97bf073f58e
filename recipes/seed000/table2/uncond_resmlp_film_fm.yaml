# The tactile-exploration paper, Table II, row "ResMLP (FiLM) - FM".
base: [uncond_resmlp_fm.yaml]
description: "Table II: ResMLP (FiLM) - FM"
task:
  denoiser: {time_mode: film}
