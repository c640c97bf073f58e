# The tactile-exploration paper, Table II, row "ResMLP - EDM (sigma_max = 10)".
base: [uncond_resmlp_fm.yaml]
description: "Table II: ResMLP - EDM (sigma_max = 10)"
task:
  objective: {name: edm, sigma_max: 10.0}
