# world_model_cascade.yaml with the visual-prediction paper's other UNet (its Sections 3.5 and 4.4): every stage's
# denoiser is a UNet whose encoder is a ResNet-34 (denoiser/resnet_unet, torchvision's parameter
# names), FiLM of the actions and the time right after its bottleneck and in the decoder's
# blocks. Here the encoder starts from scratch; with torchvision's ImageNet file on your disk,
# `zoo fit recipes/world_model_cascade_resnet.yaml task.denoiser.weights=/path/to/resnet34-b627a593.pth`
# starts it from ImageNet (the paper's choice), and world_model_cascade_pretrained.yaml from a
# stage pretrained on the frames. N = cascade.stages, 1 for the single model. The ResNet-34's
# 21 M parameters make a step about 2.3 times as slow as world_model_cascade.yaml's UNet here:
# 700 steps, and 1,024 predicted windows a stage, keep a stage's training within 5 minutes on
# this 2-core machine.
base: [world_model_cascade.yaml]
description: cascaded flow-matching UNets with a ResNet-34 encoder, CPU size
task:
  denoiser:
    name: resnet_unet
    decoder_channels: [128, 64, 32, 16, 16]
    embedding: multiplicative
  lr: 5.0e-4
  cascade_windows: 1024
trainer:
  max_steps: 700
