# mvcnet-track: keyframe tracking and dense RGB-D odometry. Every key is optional; the
# values below are the defaults. Usage: mvcnet-track --config configs/track.yaml ...
tracker:
  radius: 15              # frames tracked on either side of a keyframe
  min_valid_ratio: 0.3    # overlap with the keyframe below this ends a direction
  odometry:
    levels: 5             # pyramid levels, level 0 = input resolution (640x480 -> 40x30)
    max_iterations: [4, 20, 20, 20, 20]  # per level used, finest first (the last repeats)
    precision: 1.0e-5     # a level stops when the increment's norm falls below this
    nu: 5.0               # degrees of freedom of the bivariate t-distribution weights
    min_depth: 0.2        # metres: reference points used
    max_depth: 6.0
    occlusion_ratio: 0.1  # a residual is dropped when the current depth is this much nearer
    use_depth: true       # geometric (depth) residual; false = photometric only
    min_residuals: 200    # fewer valid residuals at the finest level: failure
    max_translation: 0.3  # metres: moving further from the initial estimate fails ("jump")
    max_rotation_deg: 20
    min_level_size: 20    # coarser levels are skipped when smaller than this (pixels)
    finest_level: -1      # -1: the first level at most 320 px wide; 0: full resolution
    subsample: [4, 2, 1]  # one pixel in k per level used, finest first, spread evenly (1 = all)
    compensate_depth_delay: true  # move each depth map to its colour instant (TUM fr1: ±15 ms)
    max_delay_interval: 0.1       # seconds: longer pairs are not compensated
