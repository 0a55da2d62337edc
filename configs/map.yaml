# mvcnet-map: every key with its default (tests check that this file and the code agree).
# mvcnet-map --config configs/map.yaml [--set map.voxel_size=0.01 ...]
map:
  source: fused            # fused | single: mvcnet-fuse's probabilities/<name>.npy or
                           # probabilities/single/<name>.npy (mvcnet-fuse --probabilities)
  geometry: keyframes      # keyframes | all_frames: also the depth of every other frame of
                           # the sequence files, into the TSDF only (labels: keyframes only)
  voxel_size: 0.02         # metres
  truncation: 0.08         # TSDF truncation, metres; voxels this close to a measured
                           # surface also accumulate the view's class log-probabilities
  depth_min: 0.1           # metres; depth outside [depth_min, depth_max] is not integrated
  depth_max: 4.0
  probability_floor: 0.0001  # probabilities are clamped to at least this before the log
                           # (the 16-bit labels reach down to e^-64: a lower floor acts as it)
  max_memory_gb: 0         # refuse a map estimated above this (0: the memory available;
                           # the estimate and its bound: docs/reliability.md)
  label_mesh_distance: 0.05  # --label-mesh and --evaluate's true mesh_dense.ply: a vertex
                           # with no observed neighbour voxel takes
                           # the nearest observed voxel within this (metres), else label 0
render:
  width: 640               # of each view (top, perspective) in map.png
  height: 480
  cut: 0.8                 # the top view leaves out the top 20% of the map's height (ceiling)
evaluate:
  depth_tolerance: 0.05    # metres: a vertex is seen by a labelled view within this depth
  distance_threshold: 0.05 # metres: completeness, and map vertices counted on the surface
  sample_spacing: 0.02     # metres between points sampled on the true surface
  scanned: false           # also the completeness of the surface any frame of the sequence
                           # files sees (reads every frame's depth)
