# MVCNet-Mono: FuseNet-SF3 with deep supervision at every decoder scale, single view.
base: [base.yaml, datasets/nyu13.yaml]
run:
  name: mvcnet_mono
  output: runs/mvcnet_mono
model:
  variant: mono
data:
  sequences_per_batch: 6
  frames_per_sequence: 0
  augment: true
train:
  iterations: 290000
