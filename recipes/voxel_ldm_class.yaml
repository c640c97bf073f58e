# The pre-grasp paper's class-conditional voxel latent diffusion: the voxel VAE stage (reused when fitted),
# the classifier that scores samples, then flow matching in the VAE's 8^3 x 4 latent space with
# an attention 3D UNet conditioned on the class (FiLM + cross-attention), trained for
# classifier-free guidance (10% of the classes dropped to a learned null). Evaluated on test
# (class-conditional at guidance scale 2, unconditional, a random training shape of the class,
# the VAE's reconstruction) and on the held-out family's test half, ood_test (unconditional): PointFlow's MMD-CD,
# COV-CD and 1-NNA over 100 + 50 shapes and the classifier's accuracy. CPU size: the whole job
# runs on a 2-core machine in about 22 minutes from an empty cache, 13 once the VAE and
# classifier stages exist (reused by hash); recipes/paper/ has the paper's size.
description: class-conditional voxel LDM (flow matching, 3D UNet, CFG), CPU size
seed: 0
requires:
  vae: voxel_vae.yaml
  classifier: voxel_classifier.yaml
data: ${requires.vae.data}
task:
  name: voxel_ldm
  vae: ${requires.vae.task.vae}
  denoiser:
    name: unet
    channels: 32
    channel_mult: [1, 2]
    blocks: 1
    attention_levels: [1]
    heads: 4
  objective: {name: flow_matching, sampler: euler}
  conditioner: {name: class_label, dim: 64}
  n_classes: 4
  p_uncond: 0.1
  guidance_scale: 2.0
  lr: 1.0e-3
  sample_steps: 50
  eval_shapes: 100
  eval_points: 1024
  batch_size: 32              # this stage's own; the data node is the VAE's
trainer:
  max_steps: 2800           # 50 epochs of 56 batches of 32, validated after the 25th and the 50th
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 25
  log_every_n_steps: 20
logger: wandb
