# The demo's FuseNet-SF3 (scripts/demo.sh).
base: [../fusenet_sf3.yaml, ../datasets/demo.yaml, common.yaml]
run:
  name: demo_fusenet_sf3
  output: runs/demo/fusenet_sf3
