# mvcnet sequence file: a labelled keyframe and the frames tracked to it (README: Sequence files)
format: mvcnet-sequence
version: 2
dataset: ..
camera: {fx: 26.239999999999998, fy: 26.239999999999998, cx: 15.5, cy: 11.5, width: 32, height: 24, depth_scale: 5000}
keyframe:
  timestamp: 1000.0666666666667
  rgb: rgb/1000.066667.png
  depth: depth/1000.066667.png
  labels: label/1000.066667.png
  T_world_key: [0.98006657784124163, -0.19866933079506122, 0, 1.5, 0.19866933079506122, 0.98006657784124163, 0, -0.25, 0, 0, 1, 2, 0, 0, 0, 1]
frames:
  - timestamp: 1000
    offset: -2
    rgb: rgb/1000.000000.png
    depth: depth/1000.000000.png
    T_key_frame: [0.99972940721104508, -0.00041063713336279926, -0.023258197148465831, 0.02341221828767992, 0.00062561651462568479, 0.99995714558579196, 0.0092366441899108531, -0.0012578750967402463, 0.023253407522959513, -0.0092486955328354176, 0.99968682129430508, 0.0045349110674428594, 0, 0, 0, 1]
    quality: {source: groundtruth, valid_ratio: 1, residual: 0, iterations: 0}
