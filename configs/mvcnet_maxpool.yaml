# MVCNet-MaxPool: multi-view consistency training (paper Sec. IV), 2 sequences x
# (1 keyframe + 2 tracked frames) per step, no augmentation, deep supervision.
base: [base.yaml, datasets/nyu13.yaml]
run:
  name: mvcnet_maxpool
  output: runs/mvcnet_maxpool
model:
  variant: maxpool
data:
  sequences_per_batch: 2
  frames_per_sequence: 2
train:
  iterations: 80000
