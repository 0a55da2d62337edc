# Shared by every variant: the paper's optimisation and input (Sec. V-A). A variant's
# config names this file under `base:` and overrides keys. Every key of mvcnet-train is
# listed here with the value it takes when no file sets it (the code's default: a test
# checks that the two agree key by key); unknown keys are errors.
run:
  name: run
  output: ""                  # run folder (empty: runs/<name>): config.resolved.yaml, checkpoints/, ...
model:
  variant: mono               # mono | augment | bayesian | maxpool
  width: 1.0                  # channel multiplier (1 = VGG16)
  fused_blocks: 3             # depth blocks fused into the RGB branch ("SF3")
  dropout: 0.5
  sync_bn: auto               # several processes: batch norm over all their images (auto: on; docs/distributed.md)
  batch_norm: batch           # batch: each batch's statistics | frozen: the running ones the weights came with (fine-tuning)
  keyframe_loss: false        # bayesian, maxpool: also supervise the keyframe's own scores (docs/study.md)
  depth_normalization: scale  # scale: depth / max_depth; minmax: per image to [0, 1]
  max_depth: 10.0             # metres
  occlusion_tol: 0.05         # relative depth difference of the warping's occlusion test
  vgg16: ""                   # ImageNet VGG16 weights (torchvision state dict) for the encoders
  init: ""                    # fine-tuning: all weights from a checkpoint or plain export (optimiser, schedule afresh)
data:
  classes: nyu13              # nyu13 | nyu40 | a file with one class name per line
  width: 320                  # network input (images resized: colour bicubic, depth/labels nearest)
  height: 240
  train: []                   # folders with */sequences/*.yaml (mvcnet-track output), or files
  train_split: ""             # with splits.yaml in those folders: the split's scenes only
  val: []
  val_split: ""
  val_limit: 0                # validate on at most this many keyframes (0 = all)
  sequences_per_batch: 2
  frames_per_sequence: 2      # tracked frames per keyframe; 0 = single-view batches
  initial_pool: 10            # frames drawn from the nearest ones first ...
  pool_growth: 10             # ... and this many further-away ones added ...
  growth_every: 5             # ... every this many epochs
  augment: false              # single-view augmentation (scale, crop, mirror)
  augment_scale_min: 0.8
  augment_scale_max: 1.2
  augment_mirror: true
  workers: 2                  # background loading threads
  prefetch: 4                 # batches decoded ahead
train:
  iterations: 100000
  optimizer: sgd              # sgd (the paper's) | adam (momentum is SGD's only)
  lr: 1.0e-3
  momentum: 0.9
  weight_decay: 5.0e-4
  lr_decay: 0.9               # lr x 0.9 ...
  lr_step: 30000              # ... every 30k iterations
  scale_weights: [1, 1, 1, 1, 1]  # deep supervision, coarse (1/16) to fine (1/1)
  class_weights: none         # none | median_frequency
  seed: 0
  log_every: 20
  val_every: 1000
  checkpoint_every: 1000
  early_stop_patience: 0      # stop after this many validations without an improvement (0: run all iterations, the cap)
  early_stop_min_delta: 0.0   # ... of more than this validation mIoU (fraction: 0.005 = half a point)
  device: cpu                 # any LibTorch device: cpu, cuda, cuda:1, mps, xpu (docs/nyu_gpu.md)
  dtype: float32              # float32 | float64 (exactness checks: about 2x slower; exports are float32)
  memory_format: contiguous   # contiguous | channels_last: the convolutions' layout (docs/benchmarks.md: NCHW is faster at full width)
  threads: 0                  # 0 = all cores (several processes on a machine: shared among them)
  dist_backend: auto          # several processes: gloo (CPU tensors) | nccl (CUDA, where built) | auto
  dist_timeout_s: 300         # several processes: a rank that is gone or stuck ends the run after this
