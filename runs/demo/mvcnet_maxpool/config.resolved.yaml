run:
  name: demo_mvcnet_maxpool
  output: runs/demo/mvcnet_maxpool
model:
  variant: maxpool
  width: 0.25
  fused_blocks: 3
  dropout: 0.1
  depth_normalization: scale
  max_depth: 10.0
  occlusion_tol: 0.05
  vgg16: ""
data:
  classes: nyu13
  width: 128
  height: 96
  train: [runs/demo/track]
  train_split: train
  val: [runs/demo/track]
  val_split: test
  val_limit: 0
  sequences_per_batch: 2
  frames_per_sequence: 2
  initial_pool: 10
  pool_growth: 10
  growth_every: 5
  augment: false
  augment_scale_min: 0.8
  augment_scale_max: 1.2
  augment_mirror: true
  workers: 2
  prefetch: 4
train:
  iterations: 700
  optimizer: sgd
  lr: 0.05
  momentum: 0.9
  weight_decay: 5.0e-4
  lr_decay: 0.5
  lr_step: 250
  scale_weights: [1, 1, 1, 1, 1]
  class_weights: none
  seed: 0
  log_every: 20
  val_every: 175
  checkpoint_every: 175
  device: cpu
  threads: 0
