# Issue 39: seed 002's Table 2 ablation rows (recipes/sweeps/seed002_ablation.yaml) on surfaces
# whose colour does not carry the material type (`data.colour: independent`, see
# recipes/sweeps/seed002_colour.yaml). On the colour-by-type surfaces cluster fusion adds almost
# nothing (the clusters can be read off the colour); here the type shows only through texture,
# relief and specularity, the seed's setting for its fall without cluster fusion. One seed, an
# ablation: each point trains a GAN, about 10 minutes each here ("Ours" is seed002_colour.yaml's
# point, reused by hash when it matches).
# Run:   zoo sweep recipes/sweeps/seed002_colour_ablation.yaml
# Table: zoo compare recipes/sweeps/seed002_colour_ablation.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_colour_ablation
description: "Issue 39: the Vision2Touch Table 2 ablation on colour-independent surfaces (one seed)"
recipe: ../vision_to_touch.yaml
set:
  # the features stage is shared by every stage that requires it, so this reaches them all
  requires.features.data.colour: independent
points:
  - {label: "Ours, colour independent of type"}
  - {label: "w/o L_fm, colour independent of type", set: {task.alpha: 0}}
  - {label: "w/o L_est, colour independent of type", set: {task.beta: 0}}
  - {label: "w/o cluster fusion, colour independent of type", set: {task.cluster_fusion: false}}
