# The starting network, the stand-in for the paper's ImageNet VGG16 (protocol v2,
# docs/study.md): MVCNet-Mono from scratch on a world of its own (mvcnet-synth --seed 0,
# the development world: 160 rooms x 18 frames, labels on every frame, keyframes every
# 6), which shares no room with the demo's or the study's world. Every fine-tuned model
# starts from its last weights; it is itself scored as a row of every table. Not run on
# the compared rooms, so no compared objective has trained on them before fine-tuning.
base: [../mvcnet_mono.yaml, common.yaml]
run:
  name: demo_start
  output: runs/demo/start
data:
  classes: nyu13
  train: [runs/demo/start_world]
  train_split: train
  val: []                     # a fixed schedule: nothing of the compared worlds chooses it
  val_split: ""
train:
  iterations: 2000
  lr: 2.0e-3
  lr_step: 700
  lr_decay: 0.5
