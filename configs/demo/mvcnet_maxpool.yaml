# The demo's MVCNet-MaxPool (scripts/demo.sh).
base: [../mvcnet_maxpool.yaml, ../datasets/demo.yaml, common.yaml]
run:
  name: demo_mvcnet_maxpool
  output: runs/demo/mvcnet_maxpool
