# The study's mvcnet_mono (protocol v2): the variant's own settings, the demo's size and optimiser,
# fine-tuned from the study's starting network to convergence (scripts/study.sh sets
# run.output and train.seed).
base: [../mvcnet_mono.yaml, ../datasets/study.yaml, ../demo/common.yaml, finetune.yaml]
run:
  name: study_mvcnet_mono
  output: runs/study/mvcnet_mono/seed0
