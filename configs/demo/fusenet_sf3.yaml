# The demo's FuseNet-SF3 (scripts/demo.sh), fine-tuned from the starting network (start.yaml).
base: [../fusenet_sf3.yaml, ../datasets/demo.yaml, common.yaml, finetune.yaml]
run:
  name: demo_fusenet_sf3
  output: runs/demo/fusenet_sf3
