# The class-conditional voxel LDM of the pre-grasp paper's grasp experiment: voxel_ldm_class.yaml with
# its VAE (and so its data, and its classifier's) on the grasp model's 500 training shapes only
# (grasp_voxel_vae.yaml). grasp_finetune_generated.yaml generates its 500 shapes from it. It
# validates once, at its last step, so that its weights are the last ones, not picked by the
# val shapes the grasp models are evaluated on.
description: class-conditional voxel LDM on the grasp experiment's 500 training shapes
base: voxel_ldm_class.yaml
requires:
  vae: grasp_voxel_vae.yaml
task:
  eval_shapes: 50
trainer:
  check_val_every_n_epoch: null   # validated by steps: once, after the last of the 2,800
  val_check_interval: ${trainer.max_steps}
