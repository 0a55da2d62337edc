#!/usr/bin/env bash
# The main job on the synthetic default, end to end (README, "The two commands"):
# build the tools, generate a small synthetic world, track it with the pose module
# (DVO poses, not the true ones), train the demo configs of FuseNet-SF3 (single view)
# and MVCNet-MaxPool, fuse 50 views into every test keyframe, evaluate, and print the
# table. Everything goes to runs/demo/ (replaced on every run). About 20 minutes on
# 2 CPU cores, build included.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
out=runs/demo
start=$(date +%s)
stamp() { echo; echo "== [$(( $(date +%s) - start )) s] $*"; }

stamp "build"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mvcnet-synth mvcnet-track mvcnet-train mvcnet-fuse mvcnet-eval
bin="$build/bin"
rm -rf "$out"
mkdir -p "$out"

stamp "synthetic world: 8 rooms x 150 frames, 160x120 (6 train / 2 test scenes)"
"$bin/mvcnet-synth" --out "$out/synth" --scenes 8 --frames 150 --width 160 --height 120 \
  --keyframe-every 15 --radius 15 --seed 0 --preview

stamp "tracking every scene with the dense RGB-D odometry"
MVCNET_BIN="$bin" scripts/track_dataset.sh "$out/synth" "$out/track" --keyframe-every 15 \
  --radius 15 >"$out/track.log" 2>&1 || { cat "$out/track.log"; exit 1; }
grep -h "RPE per frame" "$out/track.log" | sed 's/^.*\] /  /' || true

reports=()
for model in fusenet_sf3 mvcnet_maxpool; do
  stamp "training configs/demo/$model.yaml"
  "$bin/mvcnet-train" --config "configs/demo/$model.yaml"
  stamp "fusing 50 views into every test keyframe ($model)"
  "$bin/mvcnet-fuse" --model "$out/$model/model.pt" --sequences "$out/track" --split test \
    --out "$out/$model/fused" --views 50
  stamp "evaluating ($model)"
  name=$([ "$model" = fusenet_sf3 ] && echo FuseNet-SF3 || echo MVCNet-MaxPool)
  "$bin/mvcnet-eval" --pred "$out/$model/fused" --gt "$out/$model/fused/gt" --name "$name" \
    --out "$out/$model/eval"
  reports+=("$out/$model/eval/report.json")
done

stamp "results (test scenes, 13 classes, %)"
"$bin/mvcnet-eval" --compare "${reports[@]}" --out "$out/results.md"
cat <<EOT

Pictures: $out/synth/preview.png (the data), $out/<model>/curves.png (training),
$out/<model>/fused/color/ (single-view, fused and ground-truth labels in the paper's
colours), $out/<model>/eval/errors/ and confusion_*.png; tables: $out/results.md and
$out/<model>/eval/report.md. Total: $(( $(date +%s) - start )) s.
EOT
