# The pre-grasp paper's grasp model: a PointNet evaluator of parallel-jaw candidates (6-DOF GraspNet's
# evaluator, on the seen cloud in each candidate's hand frame), trained on N = 500 real built-in
# shapes: one depth view each, up to 64 antipodal candidates a view, each labelled by force
# closure on the true mesh (datamodule/grasp_views). The shapes are the voxel data's of
# grasp_voxel_vae.yaml (same n_shapes, split and seed), so the voxel LDM that
# grasp_finetune_generated.yaml requires saw these 500 training shapes and no other.
# Validated once, after training: no stage of the experiment picks its weights by real val shapes.
description: grasp evaluator (PointNet) on one view of 500 built-in shapes, force-closure labels
seed: 0
data:
  name: grasp_views
  n_shapes: 556             # 500 train + 56 val, as grasp_voxel_vae.yaml's
  val_fraction: 0.1
  heldout_family: composite
  n_heldout: 100
  n_extra: 500              # the control's 500 more real shapes (seeds no other stage uses)
  n_test: 400               # the reported split: 400 (val has 56, too few for intervals)
  cube_side_m: 0.15         # a built-in shape is 0.135 m long: the 0.08 m opening is 0.53 cube units
  opening_m: 0.08
  view_points: 1024
  view_resolution: 96
  candidates: 64
  approaches: 4
  mu: 0.5
  epsilon_min: 0.01
  batch_size: 64
task:
  name: grasp_net
  evaluator: {name: pointnet, point_channels: [32, 64, 128], head_channels: [64, 32]}
  points: 256
  lr: 1.0e-3
  weight_decay: 1.0e-4
  ks: [1, 5, 10]
  tau: 50                   # seen points between the jaws, the paper's criterion (a quarter of candidates have fewer)
  pictures: 4
trainer:
  max_epochs: 6
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 6
  log_every_n_steps: 20
logger: wandb
