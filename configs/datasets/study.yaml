# The study's data (scripts/study.sh, protocol v2): the sparse-label world (mvcnet-synth
# --seed 2 --sparse-labels) tracked with the pose module; validation on its validation
# rooms (held out of training), never on the test rooms. The dense-label condition
# replaces both folders on the command line (scripts/study.sh).
data:
  classes: nyu13
  train: [runs/study/track]
  train_split: train
  val: [runs/study/track]
  val_split: val
