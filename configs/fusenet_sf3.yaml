# FuseNet-SF3 (Hazirbas et al.): single view, the finest scale supervised only, with
# the single-view augmentation. 6 keyframes per step (the images of a multi-view step).
base: [base.yaml, datasets/nyu13.yaml]
run:
  name: fusenet_sf3
  output: runs/fusenet_sf3
model:
  variant: mono
data:
  sequences_per_batch: 6
  frames_per_sequence: 0
  augment: true
train:
  iterations: 190000          # the paper's FuseNet-SF3 model (Table I notes)
  scale_weights: [0, 0, 0, 0, 1]
