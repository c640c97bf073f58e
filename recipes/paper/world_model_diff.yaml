# The visual-prediction paper's difference-prediction world model at about the paper's size, for a GPU: a UNet of
# hidden width 256 at its widest (64 / 128 / 256 channels, two blocks a level, attention at
# 16^2 and 8^2), horizon 10, 50 epochs over 2,000 episodes.
base: [../world_model_diff.yaml]
description: action-conditioned next-frame prediction at the paper's size (hidden 256), for a GPU
data:
  n_episodes: 2000
  n_heldout: 100
  batch_size: 64
task:
  denoiser:
    channels: 64
    channel_mult: [1, 2, 4, 4]
    blocks: 2
    attention_levels: [2, 3]
    heads: 8
  conditioner: {name: actions, dim: 256, hidden: 512}
  horizon: 10
  eval_rollouts: 200
trainer:
  max_steps: 55000            # 50 epochs of about 1,080 batches of 64
  check_val_every_n_epoch: 5
