# Issue 39: seed 002's Table 1 on surfaces whose colour does not carry the material type. In the
# built-in surfaces each type has its own colour, so a model can read the type (and with it
# compliance and the thermal class) off the colour, and a change of lighting breaks it; the
# paper's photographs vary in colour within a type. `data.colour: independent` paints every
# material with the colour of a type drawn at random (the same palette, the same materials
# otherwise: tests/systems/vision_to_touch/test_surfaces.py measures the spread within and
# between types). Every stage reads the same surfaces: the FID features, the clusters, the
# CNN and the GAN. Rows: the GAN, the CNN and the training mean, on test and ood_test, over
# three seeds; its pair on the colour-by-type surfaces is recipes/sweeps/vision_to_touch_seeds.yaml.
# The FID's features are trained on these surfaces too (every stage reads the features
# stage's data), so FIDs here compare the rows of this table, not this table with the other.
# About 25 minutes a seed here (a 2-core CPU; the surfaces and FID features once).
# Run: zoo sweep recipes/sweeps/seed002_colour.yaml
# Table: zoo compare recipes/sweeps/seed002_colour.yaml --metric 'mean_*' --metric fid --out docs/results/vision_to_touch_colour_test
# Per property: zoo compare recipes/sweeps/seed002_colour.yaml --metric 'r2_*' --out docs/results/vision_to_touch_colour_test_r2
description: "Issue 39: vision to touch on surfaces whose colour is independent of the type, three seeds"
recipe: ../vision_to_touch.yaml
set:
  # the features stage is shared by every stage that requires it (one FID instrument), so
  # this reaches the clusters, the CNN and the GAN too
  requires.features.data.colour: independent
points:
  - {label: "GAN from one -45° image, colour independent of type"}
seeds: [0, 1, 2]
