# The shared initialisation, the stand-in for the paper's ImageNet VGG16 encoder: MVCNet-
# Mono (single view, deep supervision, augmentation) trained from scratch on the
# training rooms' keyframes. Every model of the demo and the study is fine-tuned from its
# last weights (finetune.yaml, model.init) for the same number of iterations.
base: [../mvcnet_mono.yaml, ../datasets/demo.yaml, common.yaml]
run:
  name: demo_pretrain
  output: runs/demo/pretrain
train:
  iterations: 2000
  lr: 2.0e-3
  lr_step: 700
  lr_decay: 0.5
