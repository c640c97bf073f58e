# Issue 39, a diagnostic for claims 003-08 to 003-10: why the cascades on rollout contexts
# still lose to the single model (docs/results/world_model_cascade_contexts_test.md). Their
# last stage, which samples the whole rollout, is a weaker one-step predictor than the single
# model even from an all-true context (PSNR@1 21.5626 against 24.5398 on test): stage i > 1
# starts from random weights and trains its 1,000 steps on 2,048 windows, where stage 1
# trained on every window. This row starts each stage from the one before it
# (`task.cascade_init: previous`) on rollout contexts; if its PSNR@1 nears the single model's,
# the stages' own training, not the contexts, is what the cascade lacks. One seed, on val and
# ood_val (a diagnostic chooses nothing). About 17 minutes here.
# Run: zoo sweep recipes/sweeps/seed003_cascade_contexts_init.yaml
# Table: zoo compare recipes/sweeps/seed003_cascade_contexts_init.yaml --out docs/results/world_model_cascade_contexts_init_val
description: "Issue 39: cascade of 3 on rollout contexts, each stage started from the previous (diagnostic)"
recipe: ../world_model_cascade.yaml
points:
  - {label: "difference (cascade of 1)", set: {cascade.stages: 1}}
  - {label: "cascade of 3, rollout contexts", set: {cascade.stages: 3, task.cascade_contexts: rollout}}
  - {label: "cascade of 3, rollout contexts, each stage started from the previous", set: {cascade.stages: 3, task.cascade_contexts: rollout, task.cascade_init: previous}}
evaluate_splits: [val, ood_val]
