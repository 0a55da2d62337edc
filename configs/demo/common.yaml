# What makes the demo train in minutes on 2 CPU cores: a narrow network at 160x120.
model:
  width: 0.125
  dropout: 0.1
data:
  width: 160
  height: 120
train:
  iterations: 600
  lr: 0.01
  lr_step: 200
  lr_decay: 0.5
  log_every: 20
  val_every: 100
  checkpoint_every: 100
