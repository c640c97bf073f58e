# Issue 39: the visual-prediction paper's cascades on test, once, after
# recipes/sweeps/seed003_cascade_contexts.yaml chose between the two ways to train their stages
# on val (docs/results/world_model_cascade_contexts_val.md, one seed). Rollout contexts won on
# val for both cascades: mean PSNR 19.7342 against 18.8184 for the cascade of 3, 19.9868
# against 19.0408 for the cascade of 5; neither beat the single model's 20.7917. The rows are
# that sweep's, reused by hash: every fit evaluated test and ood_test when it finished, and
# this sweep reads those numbers, choosing nothing. The "as they were" rows stay beside the
# chosen ones so that the test table shows the size of the choice. One seed (an ablation).
# Run: zoo sweep recipes/sweeps/seed003_cascade_contexts_test.yaml
# Table: zoo compare recipes/sweeps/seed003_cascade_contexts_test.yaml --out docs/results/world_model_cascade_contexts_test
description: "Issue 39: cascades on rollout contexts (chosen on val) on test, one seed"
recipe: ../world_model_cascade.yaml
points:
  - {label: "difference (cascade of 1)", set: {cascade.stages: 1}}
  - {label: "cascade of 3", set: {cascade.stages: 3}}
  - {label: "cascade of 3, rollout contexts (chosen on val)", set: {cascade.stages: 3, task.cascade_contexts: rollout}}
  - {label: "cascade of 5", set: {cascade.stages: 5}}
  - {label: "cascade of 5, rollout contexts (chosen on val)", set: {cascade.stages: 5, task.cascade_contexts: rollout}}
