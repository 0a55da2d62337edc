#!/usr/bin/env bash
# The main job on the synthetic default, end to end (README, "The two commands"), with
# the study's recipe (protocol v2, docs/study.md): build the tools; train the starting
# network (configs/demo/start.yaml, the stand-in for the paper's ImageNet start) on a
# world of its own (seed 0); generate the sparse-label world (seed 1: 128 rooms of 61
# frames, a labelled keyframe every 30; 80 training, 16 validation, 32 unseen rooms) and
# track it with the pose module (DVO poses, not the true ones); fine-tune FuseNet-SF3
# (single view) and MVCNet-MaxPool from the start to convergence on the validation rooms;
# fuse up to 50 views into every test keyframe, evaluate the three networks (single
# view, fused, multi-view consistency) and print the table; then build the semantic 3D
# map of the first test room from each fine-tuned model's single-view and fused
# probabilities (tracked poses, and the true ones for MVCNet-MaxPool's fused map), score
# the maps and print their table. Everything goes to runs/demo/ (replaced on every run).
# 629 s on 2 CPU cores after the build (2026-12-18, ba73fb4); scripts/study.sh runs the full
# comparison.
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

stamp "the starting network's world: 160 rooms x 18 frames, labels on every frame, seed 0"
"$bin/mvcnet-synth" --out "$out/start_world" --scenes 160 --frames 18 --width 160 --height 120 \
  --keyframe-every 6 --radius 6 --test-fraction 0 --seed 0

stamp "the starting network: configs/demo/start.yaml (MVCNet-Mono from scratch on its own world)"
"$bin/mvcnet-train" --config configs/demo/start.yaml

stamp "sparse-label world: 128 rooms x 61 frames, 160x120, a labelled keyframe every 30 (80 train / 16 val / 32 test rooms), seed 1"
"$bin/mvcnet-synth" --out "$out/synth" --scenes 128 --frames 61 --width 160 --height 120 \
  --keyframe-every 30 --radius 15 --val-fraction 0.125 --test-fraction 0.25 --sparse-labels \
  --seed 1 --preview

stamp "tracking every scene with the dense RGB-D odometry"
MVCNET_BIN="$bin" scripts/track_dataset.sh "$out/synth" "$out/track" --radius 15 \
  >"$out/track.log" 2>&1 || { cat "$out/track.log"; exit 1; }
grep -h "chained: RPE per frame" "$out/track.log" |
  sed 's/.*RPE per frame \([0-9.]*\) mm \/ \([0-9.]*\) deg.*/\1 \2/' |
  awk '{ n++; t += $1; r += $2; if (n == 1 || $1 < lo) lo = $1; if ($1 > hi) hi = $1 }
    END { if (n) printf "  %d scenes: RPE per frame %.2f mm on average (%.2f to %.2f), %.3f deg\n", n, t / n, lo, hi, r / n }' || true

reports=()
for model in start fusenet_sf3 mvcnet_maxpool; do
  if [ "$model" != start ]; then
    stamp "fine-tuning configs/demo/$model.yaml from the starting network, to convergence"
    "$bin/mvcnet-train" --config "configs/demo/$model.yaml"
  fi
  stamp "fusing up to 50 views into every test keyframe ($model)"
  "$bin/mvcnet-fuse" --model "$out/$model/model.pt" --sequences "$out/track" --split test \
    --out "$out/$model/fused" --views 50
  stamp "evaluating ($model)"
  case $model in
    start) name="starting network" ;;
    fusenet_sf3) name=FuseNet-SF3 ;;
    *) name=MVCNet-MaxPool ;;
  esac
  "$bin/mvcnet-eval" --pred "$out/$model/fused" --gt "$out/$model/fused/gt" --name "$name" \
    --out "$out/$model/eval"
  reports+=("$out/$model/eval/report.json")
done

stamp "results (test keyframes of the 32 unseen rooms, 13 classes, %)"
"$bin/mvcnet-eval" --compare "${reports[@]}" --out "$out/results"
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
colours), $out/<model>/eval/errors/ and confusion_*.png, $out/results/comparison.png (the table),
$out/<model>/map_{single,fused}/map.png (the 3D map; map.ply opens in MeshLab/Open3D);
tables: $out/results/comparison.md, $out/map_results.md and $out/<model>/eval/report.md. Consistency: the share of
keyframe pixels labelled as the network labels the same surface point in the fused views.
Total: $(( $(date +%s) - start )) s.
EOT
