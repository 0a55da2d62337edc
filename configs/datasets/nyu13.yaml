# NYU Depth v2, 13 classes: mvcnet-prepare-nyu --classes nyu13 --out data/nyu13, then
# scripts/track_dataset.sh data/nyu13 data/nyu13_track (docs/nyu_gpu.md).
data:
  classes: nyu13
  train: [data/nyu13_track]
  train_split: train
  val: [data/nyu13_track]
  val_split: val   # held-out training scenes (splits.yaml); never the test split
