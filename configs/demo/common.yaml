# What makes the demo and the study train in minutes on 2 CPU cores (docs/results.md),
# chosen on the development world (mvcnet-synth --seed 0, now the starting network's
# world): a quarter-width network at 96x72; Adam (72.4 against SGD's 64.9 % pixel
# accuracy after 1200 iterations from scratch); median-frequency class weights (mIoU 23.0
# against 19.3 % after 1000); and many short rooms rather than few long ones (160 rooms x
# 18 frames gave 29.8 % mIoU after 1000 iterations where 40 x 60 gave 23.0). Validation,
# where there is any, is on the validation rooms (datasets/*.yaml), never the test rooms.
model:
  width: 0.25
  dropout: 0.1
data:
  width: 96
  height: 72
train:
  optimizer: adam
  weight_decay: 1.0e-4
  class_weights: median_frequency
  log_every: 20
  checkpoint_every: 200
