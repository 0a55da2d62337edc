# mvcnet sequence file: a labelled keyframe and the frames tracked to it (README: Sequence files)
format: mvcnet-sequence
version: 1
dataset: /.
camera: {fx: 26.239999999999998, fy: 26.239999999999998, cx: 15.5, cy: 11.5, width: 32, height: 24, depth_scale: 5000}
keyframe:
  timestamp: 1000.0666666666667
  rgb: rgb/1000.06ÿÿÿ6667.png
  depth: depth/1000.066667.png
  labels: label/1000.066667.png
frames: []
