# The tactile-exploration paper, Table II, row "ResMLP - FM": unconditional latent generation. The frozen VAE of the
# main job (reused by hash) encodes every training shape; a ResMLP (hidden 256, time embedding
# concatenated to the input) learns to generate those latents by flow matching. Evaluation:
# MMD², Coverage and Density of generated latents against the test latents, beside a random
# training latent (what a perfect generator of the training set would score). CPU size.
description: "Table II: ResMLP - FM"
requires: {vae: ../../vae_occupancy.yaml}
seed: 0
data: ${requires.vae.data}
task:
  name: latent_flow
  vae: ${requires.vae.task.vae}
  denoiser:
    name: resmlp
    hidden: 256
    blocks: 4
    time_dim: 32
    time_mode: concat
  objective: {name: flow_matching, sampler: euler}
  conditioner: null
  source: gaussian
  lr: 1.0e-3
  sample_steps: 100          # the paper trains every model to denoise in 100 steps
  pictures: 0
  eval_shapes: null          # every test shape: the generative metrics need many samples
  batch_size: 256
trainer:
  max_steps: 2000
  accelerator: auto
  devices: 1
  # one validation, at the last step: the table reports the last weights
  val_check_interval: ${trainer.max_steps}
  check_val_every_n_epoch: null
  log_every_n_steps: 50
logger: wandb
