# The stage that pretrains the visual-prediction paper's ResNet-34 encoder where ImageNet weights cannot be had:
# denoising autoencoding of single training frames (task/frame_denoiser), the frames of
# world_model_cascade.yaml's data (32x32 wrist camera). world_model_cascade_pretrained.yaml
# starts every stage's encoder from this one's; with torchvision's ImageNet file on your disk,
# run world_model_cascade_resnet.yaml with task.denoiser.weights instead (README, "World model").
# About 3 minutes here.
description: ResNet-34 UNet as a denoising autoencoder of the training frames (encoder pretraining), CPU size
seed: 0
data:
  name: robot_video
  n_episodes: 240
  val_fraction: 0.1
  n_heldout: 24
  steps: 40
  cameras: [wrist, exterior]
  camera: wrist
  frame_size: 32
  context_frames: 5
  batch_size: 32
task:
  name: frame_denoiser
  frame_size: ${data.frame_size}
  denoiser:
    name: resnet_unet
    decoder_channels: [128, 64, 32, 16, 16]
  max_sigma: 1.0
  eval_sigma: 0.5
  lr: 1.0e-3
  batch_size: 64
trainer:
  max_steps: 400
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 1
  log_every_n_steps: 20
logger: wandb
