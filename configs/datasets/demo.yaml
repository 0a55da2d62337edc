# The demo's data (scripts/demo.sh): the sparse-label world (mvcnet-synth --seed 1
# --sparse-labels, a labelled keyframe every 30 frames) tracked with the pose module;
# the validation rooms choose the fine-tuned models' weights, the test rooms score them.
data:
  classes: nyu13
  train: [runs/demo/track]
  train_split: train
  val: [runs/demo/track]
  val_split: val
