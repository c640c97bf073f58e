# The tactile-exploration paper, Table II, row "ResMLP - eps-pred".
base: [uncond_resmlp_fm.yaml]
description: "Table II: ResMLP - eps-pred"
task:
  objective: {name: ddpm, prediction: eps, sampler: ddim}
