# The tactile-exploration paper, Table II, row "ResMLP (FiLM) - FM (h512)".
base: [uncond_resmlp_fm.yaml]
description: "Table II: ResMLP (FiLM) - FM (h512)"
task:
  denoiser: {time_mode: film, hidden: 512}
