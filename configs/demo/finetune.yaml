# Fine-tuning from the shared pretraining (pretrain.yaml): weights only, a fresh Adam and
# schedule, the same iterations for every variant (the paper's protocol).
model:
  init: runs/demo/pretrain/checkpoints/last.pt
train:
  iterations: 600
  lr: 1.0e-3
  lr_step: 300
  lr_decay: 0.5
