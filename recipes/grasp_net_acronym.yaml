# grasp_net.yaml's evaluator on ACRONYM's grasps (Eppner et al. 2021): one view of each object,
# up to 64 of its grasps as candidates (half of them successes where there are enough), labelled
# by ACRONYM's flex simulation (data.label=force_closure: zoo's test on the mesh instead).
# Give the files and the folder their object/file paths are relative to:
#   zoo fit recipes/grasp_net_acronym.yaml data.files='acronym/grasps/*.h5' \
#       data.mesh_root=acronym/ShapeNetSem-watertight
# The meshes must be watertight (ACRONYM's are made so with Manifold); data.repair=true tries
# trimesh's hole filling on the others.
description: grasp evaluator (PointNet) on ACRONYM's grasps, flex labels
seed: 0
data:
  name: acronym
  files: acronym/grasps/*.h5               # where ACRONYM's h5 files are
  mesh_root: acronym/ShapeNetSem-watertight  # the folder their object/file is relative to
  val_fraction: 0.1
  heldout_family: null
  label: flex
  opening_m: 0.08
  view_points: 1024
  view_resolution: 96
  candidates: 64
  batch_size: 64
task:
  name: grasp_net
  evaluator: {name: pointnet, point_channels: [32, 64, 128], head_channels: [64, 32]}
  points: 256
  lr: 1.0e-3
  weight_decay: 1.0e-4
  ks: [1, 5, 10]
  tau: 50
  pictures: 0               # ACRONYM's meshes are not kept with the views
trainer:
  max_epochs: 6
  accelerator: auto
  devices: 1
  check_val_every_n_epoch: 6
  log_every_n_steps: 20
logger: wandb
