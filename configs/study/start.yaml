# The study's starting network: the demo's recipe (../demo/start.yaml) on the same
# disjoint world, written by scripts/study.sh into runs/study/start_world.
base: ../demo/start.yaml
run:
  name: study_start
  output: runs/study/start
data:
  train: [runs/study/start_world]
