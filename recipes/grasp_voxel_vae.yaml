# The voxel VAE of the pre-grasp paper's grasp experiment: voxel_vae.yaml on the 556 shapes of
# grasp_net.yaml's data (500 train + 56 val, the same split), so that the LDM built on it
# (grasp_ldm_class.yaml) has seen the grasp model's 500 training shapes and no other. It
# validates once, at its last step, so that its weights are the last ones, not the best on the
# val shapes that the grasp models are evaluated on.
description: voxel VAE on the grasp experiment's 500 training shapes
base: voxel_vae.yaml
data:
  n_shapes: 556
trainer:
  check_val_every_n_epoch: null   # validated by steps: once, after the last of the 336
  val_check_interval: ${trainer.max_steps}
