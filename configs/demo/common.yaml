# What makes the demo train in minutes on 2 CPU cores: a quarter-width network at
# 128x96, trained from scratch with a larger learning rate than the paper's (which
# starts from ImageNet VGG16 weights), halved every 250 iterations.
model:
  width: 0.25
  dropout: 0.1
data:
  width: 128
  height: 96
train:
  iterations: 700
  lr: 0.05
  lr_step: 250
  lr_decay: 0.5
  log_every: 20
  val_every: 175
  checkpoint_every: 175
