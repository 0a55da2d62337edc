# The demo's MVCNet-MaxPool (scripts/demo.sh), fine-tuned from the starting network (start.yaml).
base: [../mvcnet_maxpool.yaml, ../datasets/demo.yaml, common.yaml, finetune.yaml]
run:
  name: demo_mvcnet_maxpool
  output: runs/demo/mvcnet_maxpool
