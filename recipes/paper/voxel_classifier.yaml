# The sample-scoring classifier for the paper-size voxel LDM (its data is the paper VAE's).
base: [../voxel_classifier.yaml]
description: 3D CNN classifier of the voxel shapes' families, for the paper-size LDM
trainer:
  max_steps: 2000
