# Conditional latent flow matching on contacts + normals through the frozen VAE encoder, with
# the paper's warm init: the source distribution's mean is the VAE encoding of the contacts
# (the tactile-exploration paper, Sec. III-D, last row of Table III). CPU size; evaluated beside the Gaussian-source
# model by recipes/cond_fm_contacts.yaml.
description: latent FM from contacts + normals (VAE encoder), warm-init source, CPU size
requires: {vae: vae_occupancy.yaml}
seed: 0
data: ${requires.vae.data}
task:
  name: latent_flow
  vae: ${requires.vae.task.vae}
  denoiser:
    name: resmlp
    hidden: 256              # the paper's 512 costs 3.5x the time on a CPU
    blocks: 4
    time_dim: 32
    time_mode: film
  objective: {name: flow_matching, sampler: euler}
  conditioner:
    name: vae_contacts
    cond_dim: 128
    normals: true
    normal_offset: 0.05
    n_points: 512
  source: warm
  warm_sigma: 1.0
  lr: 2.0e-3
  lr_schedule: cosine
  warmup_steps: 100
  sample_steps: 10
  iou_shapes: 32
  pictures: 4
  eval_shapes: null          # every shape of test (200) and ood_test (50)
  # its own table is its row alone: the baselines (VAE reconstruction, random latent,
  # retrieval) are rows of the main job's table, which evaluates this model beside them on the
  # same grasps (recipes/cond_fm_contacts.yaml); decoding them here too cost 2 of every 3
  # minutes of this stage's evaluation
  baselines: false
  batch_size: 256            # this stage's own; the data node is the VAE's
trainer:
  max_steps: 2000
  accelerator: auto
  devices: 1
  # one validation, at the last step: the checkpoint is the cosine schedule's end, not a pick
  val_check_interval: ${trainer.max_steps}
  check_val_every_n_epoch: null
  log_every_n_steps: 50
logger: wandb
