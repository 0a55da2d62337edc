# The embedded synthetic world: mvcnet-synth --out data/synth (sequence files from the
# true poses; scripts/track_dataset.sh data/synth data/synth_track for DVO poses).
data:
  classes: nyu13
  train: [data/synth]
  train_split: train
  val: [data/synth]
  val_split: test
