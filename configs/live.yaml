# mvcnet-live: its own `live` section, every key with its default. The `tracker` section
# of configs/track.yaml and the `map` / `render` / `evaluate` sections of configs/map.yaml
# apply too (tracker.graph is not used: the map takes each pose when it is tracked).
# mvcnet-live --tum REC --model model.pt --out OUT --config configs/live.yaml [--set ...]
live:
  view_poses: chained      # chained: a view's pose towards its keyframe from the
                           # frame-to-frame chain, each prediction fused when it arrives;
                           # aligned: every view aligned to its keyframe as mvcnet-track does
                           # (2 x tracker.radius alignments more per keyframe)
  fuse_batch: 8            # views per warped sum (mvcnet-fuse's --batch: the same sums)
  frame_queue: 4           # frames waiting for tracking (the source waits: none is dropped)
  segment_queue: 2         # frames waiting for the network; a frame finding it full is
                           # skipped for labels (a keyframe displaces the newest other frame)
  map_queue: 256           # events waiting for fusion and the map (a pointer each)
  segment_delay_ms: 0      # a test hook: the network stage sleeps this long per frame
  snapshot_seconds: 10     # map.ply and map.png replaced this often (0: never; --snapshot-every)
  snapshot_keyframes: 0    # ... or after this many new keyframes (0: not by count)
  progress_seconds: 2      # a progress line this often (0: none)
