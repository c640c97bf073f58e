# world_model_cascade.yaml with seed 003's pretrained option (its Sections 3.5 and 4.4): every
# stage's denoiser is a UNet whose encoder is a ResNet-34 (denoiser/resnet_unet), FiLM of the
# actions and the time right after its bottleneck and in the decoder's blocks, the encoder
# started from world_model_encoder.yaml's (a denoising autoencoder of the training frames; with
# torchvision's ImageNet file, set task.denoiser.weights=<path> and task.pretrained_stage=null
# instead). N = cascade.stages, 1 for the single model. The ResNet-34's 21 M parameters make a
# step about 2.3 times as slow as world_model_cascade.yaml's UNet here: 700 steps, and 1,024
# predicted windows a stage, keep a stage within 5 minutes on this 2-core machine.
base: [world_model_cascade.yaml]
description: cascaded flow-matching UNets with a ResNet-34 encoder pretrained on the frames, CPU size
requires:
  encoder: world_model_encoder.yaml
data: ${requires.encoder.data}
task:
  denoiser:
    name: resnet_unet
    decoder_channels: [128, 64, 32, 16, 16]
    embedding: multiplicative
  pretrained_stage: encoder
  lr: 5.0e-4
  cascade_windows: 1024
trainer:
  max_steps: 700
