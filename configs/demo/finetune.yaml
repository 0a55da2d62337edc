# Fine-tuning from the starting network (start.yaml), protocol v2 (docs/study.md): the
# weights only, a fresh Adam and schedule, and for every model alike
# - batch norm frozen at the starting network's statistics (protocol v1's ablations: a
#   step of 2 scenes through batch norm cost any model 9-13 points mIoU);
# - trained to convergence (the paper, Sec. V): validation mIoU on the validation rooms
#   every 100 iterations, stop after 4 validations without a gain above 0.5 points, the
#   best weights exported, at most 2000 iterations.
model:
  init: runs/demo/start/checkpoints/last.pt
  batch_norm: frozen
train:
  iterations: 2000
  lr: 1.0e-3
  lr_step: 400
  lr_decay: 0.5
  val_every: 100
  checkpoint_every: 100
  early_stop_patience: 4
  early_stop_min_delta: 0.005
