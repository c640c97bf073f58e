# The tactile-exploration paper, Table II, row "1D UNet - eps-pred".
base: [uncond_resmlp_fm.yaml]
description: "Table II: 1D UNet - eps-pred"
task:
  denoiser: {name: unet1d, channels: 64, levels: 2}
  objective: {name: ddpm, prediction: eps, sampler: ddim}
