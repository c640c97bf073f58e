# The control of the pre-grasp paper's experiment: grasp_net.yaml's model fine-tuned on M = 500 more real
# shapes (data split `extra`), which neither it nor the voxel LDM has seen; the same steps,
# batch and learning rate as the fine-tuning on generated shapes (grasp_finetune_generated.yaml).
description: grasp evaluator fine-tuned on 500 more real shapes (the control)
base: grasp_net.yaml
requires:
  pretrained: grasp_net.yaml
data: ${requires.pretrained.data}   # the same shapes, views and candidates
task:
  train_on: extra
  init_from: pretrained
  lr: 5.0e-4
  compare_with: [pretrained]
trainer:
  max_epochs: -1            # the same 1,400 steps as the other fine-tuning (about 3 epochs of the
  max_steps: 1400           # extra shapes' candidates), however many candidates its shapes give
  check_val_every_n_epoch: null   # validated by steps: once, after the last (the weights
  val_check_interval: ${trainer.max_steps}        # are the last, not picked by val)
