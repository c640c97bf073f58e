# The visual-prediction paper's first world model (its Section 4.1): world_model_diff.yaml with the next frame
# itself as the flow-matching target instead of its difference to the last past frame. The
# seed found that this model largely ignores the actions; the rollout table's zero_actions and
# shuffled_actions rows (how far the rollout moves, how much worse it gets) measure that here.
# CPU size: about 11 minutes here once world_model_diff.yaml rendered the (shared) data.
base: [world_model_diff.yaml]
description: action-conditioned next-frame prediction (flow matching, 2D UNet, FiLM), next-frame target, CPU size
task:
  target: frame
