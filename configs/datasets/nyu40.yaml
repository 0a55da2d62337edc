# NYU Depth v2, 40 classes: mvcnet-prepare-nyu --classes nyu40 --out data/nyu40, then
# scripts/track_dataset.sh data/nyu40 data/nyu40_track (docs/nyu_gpu.md).
data:
  classes: nyu40
  train: [data/nyu40_track]
  train_split: train
  val: [data/nyu40_track]
  val_split: val   # held-out training scenes (splits.yaml); never the test split
