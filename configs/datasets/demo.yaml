# The demo's data (scripts/demo.sh): a small synthetic world tracked with the pose module.
data:
  classes: nyu13
  train: [runs/demo/track]
  train_split: train
  val: [runs/demo/track]
  val_split: test
