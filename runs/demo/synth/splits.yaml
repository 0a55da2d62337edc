# mvcnet-synth splits by scene (seed 0)
train: [scene_000, scene_001, scene_002, scene_003, scene_004, scene_005]
test: [scene_006, scene_007]
