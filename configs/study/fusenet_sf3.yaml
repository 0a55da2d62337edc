# The study's fusenet_sf3 (protocol v2): the variant's own settings, the demo's size and optimiser,
# fine-tuned from the study's starting network to convergence (scripts/study.sh sets
# run.output and train.seed).
base: [../fusenet_sf3.yaml, ../datasets/study.yaml, ../demo/common.yaml, finetune.yaml]
run:
  name: study_fusenet_sf3
  output: runs/study/fusenet_sf3/seed0
