# The study's fine-tuning: the demo's (../demo/finetune.yaml), from the study's starting
# network.
base: ../demo/finetune.yaml
model:
  init: runs/study/start/checkpoints/last.pt
