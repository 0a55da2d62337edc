# What makes the demo train in minutes on 2 CPU cores: a quarter-width network at
# 96x72, trained from scratch with a larger learning rate than the paper's (which
# starts from ImageNet VGG16 weights), halved every 400 iterations. At 128x96 the same
# time buys 700 iterations and gave lower scores.
model:
  width: 0.25
  dropout: 0.1
data:
  width: 96
  height: 72
train:
  iterations: 1200
  lr: 0.05
  lr_step: 400
  lr_decay: 0.5
  log_every: 20
  val_every: 300
  checkpoint_every: 300
