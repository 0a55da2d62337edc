# The demo's data (scripts/demo.sh): the synthetic world tracked with the pose module.
data:
  classes: nyu13
  train: [runs/demo/track]
  train_split: train
