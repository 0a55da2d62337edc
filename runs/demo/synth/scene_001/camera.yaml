# Intrinsics of every image of this scene (pinhole, no distortion)
fx: 131.2
fy: 131.2
cx: 79.5
cy: 59.5
width: 160
height: 120
depth_scale: 5000
