# The study's data (scripts/study.sh): the demo's world, tracked with the pose module.
data:
  classes: nyu13
  train: [runs/study/track]
  train_split: train
