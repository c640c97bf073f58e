# Issue 39: the visual-prediction paper's cascade, trained on the contexts its rollouts present.
# A stage i > 1 of recipes/world_model_cascade.yaml trains on windows whose last i - 1 frames
# its previous stage predicted, yet every rollout starts from an all-true context and reads
# one more of its own frames each step; the paper trains on "mostly model outputs".
# `task.cascade_contexts: rollout` trains each stage on 0 to i - 1 predicted frames in the
# shares a 10-step rollout presents (stage 3: 10 %, 10 %, 80 %). Rows: the single model
# (the cascade's first stage), cascades of 3 and 5 as they were, and the same on rollout
# contexts; every row by 10-frame rollouts of the wrist camera, beside copy-last-frame and
# the zeroed- and shuffled-action rollouts of the first row. The stages of the "as they
# were" rows are recipes/sweeps/seed003_cascade.yaml's, reused by hash. Choosing between the
# two is a choice: the sweep evaluates val and ood_val; the chosen setting then goes to test.
# An override reaches every stage of a chain, so the rollout rows fit their first stage again
# (the same network: stage 1 reads no predicted frames, but its hash holds the setting).
# About 17 minutes a cascade of 3 here (a 2-core CPU).
# Run: zoo sweep recipes/sweeps/seed003_cascade_contexts.yaml
# Table: zoo compare recipes/sweeps/seed003_cascade_contexts.yaml --out docs/results/world_model_cascade_contexts_val
description: "Issue 39: cascades trained on the contexts a rollout presents (CPU size)"
recipe: ../world_model_cascade.yaml
points:
  - {label: "difference (cascade of 1)", set: {cascade.stages: 1}}
  - {label: "cascade of 3", set: {cascade.stages: 3}}
  - {label: "cascade of 3, rollout contexts", set: {cascade.stages: 3, task.cascade_contexts: rollout}}
  - {label: "cascade of 5", set: {cascade.stages: 5}}
  - {label: "cascade of 5, rollout contexts", set: {cascade.stages: 5, task.cascade_contexts: rollout}}
evaluate_splits: [val, ood_val]
