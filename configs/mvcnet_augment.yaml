# MVCNet-Augment: multi-view consistency training (paper Sec. IV), 2 sequences x
# (1 keyframe + 2 tracked frames) per step, no augmentation, deep supervision.
base: [base.yaml, datasets/nyu13.yaml]
run:
  name: mvcnet_augment
  output: runs/mvcnet_augment
model:
  variant: augment
data:
  sequences_per_batch: 2
  frames_per_sequence: 2
train:
  iterations: 175000
