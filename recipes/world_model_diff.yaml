# The visual-prediction paper's action-conditioned visual prediction, its main variant: flow matching of the wrist
# camera's next frame from the 5 past frames (stacked on the UNet's input channels) and the 5
# actions (joint velocities and gripper command, through an MLP into FiLM: h' = FC(a) h + FC(t)),
# the target re-parameterised as the difference to the last past frame (the paper's Section 3.3).
# 10% of the actions are dropped for classifier-free guidance over actions. Data: the built-in
# robot video (datamodule/robot_video, docs/DATA.md), 216 training episodes of 40 steps.
# Evaluated by autoregressive rollouts of 10 frames (10 Euler steps a frame) on test and on the
# held-out episodes' test half, ood_test (block colours never seen in training): PSNR and SSIM per step, beside the
# same rollouts with zeroed and with shuffled actions and the copy-last-frame baseline.
# CPU size: about 20 minutes here from an empty cache. recipes/paper/ has the paper's size.
# On DROID-100 (a LeRobot dataset on your disk), see the README's "World model" section.
description: action-conditioned next-frame prediction (flow matching, 2D UNet, FiLM), difference target, CPU size
seed: 0
data:
  name: robot_video
  n_episodes: 240
  val_fraction: 0.1
  n_heldout: 24
  steps: 40
  cameras: [wrist, exterior]
  camera: wrist
  frame_size: 64
  context_frames: 5
  batch_size: 32
task:
  name: world_model
  target: difference
  frame_size: ${data.frame_size}
  context_frames: ${data.context_frames}
  action_dim: 4               # robot_video's (dq1, dq2, dq3, grip)
  denoiser:
    name: unet
    dims: 2
    channels: 16
    channel_mult: [1, 2, 4]   # 64^2 x 16, 32^2 x 32, 16^2 x 64
    blocks: 1
    attention_levels: [2]
    heads: 4
    embedding: multiplicative # the paper's FiLM: the actions scale, the time shifts
  objective: {name: flow_matching, sampler: euler}
  conditioner: {name: actions, dim: 128, hidden: 256}
  p_uncond: 0.1
  guidance_scale: 1.0
  lr: 1.0e-3
  sample_steps: 10
  horizon: 10
  eval_rollouts: 32
trainer:
  max_steps: 1200             # about 5 epochs of 236 batches of 32 windows
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 1
  log_every_n_steps: 20
logger: wandb
