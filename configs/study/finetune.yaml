# The study's fine-tuning: the demo's (../demo/finetune.yaml), from the study's pretraining.
base: ../demo/finetune.yaml
model:
  init: runs/study/pretrain/checkpoints/last.pt
