# mvcnet-track: keyframe tracking and dense RGB-D odometry. Every key is optional; the
# values below are the defaults. Usage: mvcnet-track --config configs/track.yaml ...
tracker:
  radius: 15              # frames tracked on either side of a keyframe
  min_valid_ratio: 0.3    # overlap with the keyframe below this ends a direction
  odometry:
    objective: joint      # dvo: photometric + depth difference (Kerl et al. 2013); joint:
                          # photometric + point-to-plane (docs/design.md, Pose: chosen by measurement)
    geometric_weight: 1.0 # joint: the point-to-plane term's weight (1: the t-distribution's alone)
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
  graph:                  # the keyframe pose graph (Ceres), optimised after the odometry
    enabled: true         # false: trajectory.txt and the keyframes' world poses stay chained
    min_valid_ratio: 0.5  # a keyframe-to-keyframe alignment needs this overlap to be an edge
    align_consecutive: false  # consecutive keyframes aligned directly (else: chained odometry)
    max_disagreement: 0.005   # metres: the reverse alignment must agree within this ...
    max_disagreement_deg: 0.25  # ... and this, or the alignment is no edge
    loop_max_distance: 0.5  # metres: earlier keyframes this near (chained estimate) are tried
    loop_max_angle_deg: 30  # ... and turned at most this much
    loop_candidates: 5    # at most this many loop alignments per keyframe, nearest first
    loop_min_seconds: 2.0 # ... among keyframes at least this much earlier (revisits only)
    max_iterations: 100   # Levenberg-Marquardt iterations
