# world_model_cascade_resnet.yaml with the ResNet-34 encoder of every stage started from
# world_model_encoder.yaml's, a denoising autoencoder of the training frames (the measured
# stand-in for the visual-prediction paper's ImageNet weights, which cannot be had here). N = cascade.stages.
base: [world_model_cascade_resnet.yaml]
description: cascaded flow-matching UNets with a ResNet-34 encoder pretrained on the frames, CPU size
requires:
  encoder: world_model_encoder.yaml
data: ${requires.encoder.data}
task:
  pretrained_stage: encoder
