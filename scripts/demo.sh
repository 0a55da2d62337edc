#!/usr/bin/env bash
# The main job on the synthetic default, end to end (README, "The two commands"):
# build the tools, generate the synthetic world (160 rooms, 120 for training and 40
# unseen), track it with the pose module (DVO poses, not the true ones), pretrain one
# network (configs/demo/pretrain.yaml, the stand-in for the paper's ImageNet start),
# fine-tune FuseNet-SF3 (single view) and MVCNet-MaxPool from it, fuse 50 views into
# every test keyframe, evaluate (single view, fused, multi-view consistency) and print
# the table; then build the semantic 3D map of the first test room from each model's
# single-view and fused probabilities (tracked poses, and the true ones for
# MVCNet-MaxPool's fused map), score the maps and print their table. Everything goes to
# runs/demo/ (replaced on every run). About 20 minutes on 2 CPU cores, build included;
# scripts/study.sh runs the full comparison.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
out=runs/demo
start=$(date +%s)
stamp() { echo; echo "== [$(( $(date +%s) - start )) s] $*"; }

stamp "build"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mvcnet-synth mvcnet-track mvcnet-train mvcnet-fuse mvcnet-eval mvcnet-map
bin="$build/bin"
rm -rf "$out"
mkdir -p "$out"

stamp "synthetic world: 160 rooms x 18 frames, 160x120 (120 train / 40 test rooms), seed 1"
"$bin/mvcnet-synth" --out "$out/synth" --scenes 160 --frames 18 --width 160 --height 120 \
  --keyframe-every 6 --radius 6 --seed 1 --preview

stamp "tracking every scene with the dense RGB-D odometry"
MVCNET_BIN="$bin" scripts/track_dataset.sh "$out/synth" "$out/track" --keyframe-every 6 \
  --radius 6 >"$out/track.log" 2>&1 || { cat "$out/track.log"; exit 1; }
grep -h "chained: RPE per frame" "$out/track.log" |
  sed 's/.*RPE per frame \([0-9.]*\) mm \/ \([0-9.]*\) deg.*/\1 \2/' |
  awk '{ n++; t += $1; r += $2; if (n == 1 || $1 < lo) lo = $1; if ($1 > hi) hi = $1 }
    END { if (n) printf "  %d scenes: RPE per frame %.2f mm on average (%.2f to %.2f), %.3f deg\n", n, t / n, lo, hi, r / n }' || true

stamp "pretraining configs/demo/pretrain.yaml (MVCNet-Mono from scratch: the shared start)"
"$bin/mvcnet-train" --config configs/demo/pretrain.yaml

reports=()
for model in fusenet_sf3 mvcnet_maxpool; do
  stamp "fine-tuning configs/demo/$model.yaml from the pretraining"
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

stamp "results (test keyframes of the 40 unseen rooms, 13 classes, %)"
"$bin/mvcnet-eval" --compare "${reports[@]}" --out "$out/results.md" --json "$out/results.json" \
  --chart "$out/results.png"
room=$(sed -n 's/^test: \[\([^],]*\).*/\1/p' "$out/synth/splits.yaml")
[ -n "$room" ] || { echo "demo: no test room in $out/synth/splits.yaml" >&2; exit 1; }
stamp "the semantic 3D map of test room $room (mvcnet-map, configs/map.yaml)"
map_rows=()
map_run() {  # name, fused folder, sequences, source, out
  "$bin/mvcnet-map" --config configs/map.yaml --fused "$2" --sequences "$3" --source "$4" \
    --out "$5" --evaluate
  map_rows+=("$(tail -n 1 "$5/scores.md" | sed "s/^|/| $1 |/")")
}
for model in fusenet_sf3 mvcnet_maxpool; do
  name=$([ "$model" = fusenet_sf3 ] && echo FuseNet-SF3 || echo MVCNet-MaxPool)
  "$bin/mvcnet-fuse" --model "$out/$model/model.pt" --sequences "$out/track/$room" \
    --out "$out/$model/room_fused" --views 50 --probabilities
  for source in single fused; do
    map_run "$name" "$out/$model/room_fused" "$out/track/$room" "$source" "$out/$model/map_$source"
  done
done
for source in single fused; do  # the same probabilities, integrated with the true poses
  map_run MVCNet-MaxPool "$out/mvcnet_maxpool/room_fused" "$out/synth/$room" "$source" \
    "$out/mvcnet_maxpool/map_${source}_true_poses"
done
cp "$out/mvcnet_maxpool/map_fused/map.png" "$out/map.png"
{
  head -n 2 "$out/mvcnet_maxpool/map_fused_true_poses/scores.md" |
    sed '1s/^|/| model |/; 2s/^|/|---|/'
  printf '%s\n' "${map_rows[@]}"
} >"$out/map_results.md"
echo
cat "$out/map_results.md"

cat <<EOT

Pictures: $out/synth/preview.png (the data), $out/<model>/curves.png (training),
$out/<model>/fused/color/ (single-view, fused and ground-truth labels in the paper's
colours), $out/<model>/eval/errors/ and confusion_*.png, $out/results.png (the table),
$out/<model>/map_{single,fused}/map.png (the 3D map; map.ply opens in MeshLab/Open3D);
tables: $out/results.md, $out/map_results.md and $out/<model>/eval/report.md. Consistency: the share of
keyframe pixels labelled as the network labels the same surface point in the fused views.
Total: $(( $(date +%s) - start )) s.
EOT
