# The tactile-exploration paper, Table II, row "ResMLP - v-pred".
base: [uncond_resmlp_fm.yaml]
description: "Table II: ResMLP - v-pred"
task:
  objective: {name: ddpm, prediction: v, sampler: ddim}
