# The study's shared pretraining: the demo's recipe on the same world (scripts/study.sh).
base: [../demo/pretrain.yaml, ../datasets/study.yaml]
run:
  name: study_pretrain
  output: runs/study/pretrain
