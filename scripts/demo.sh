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
# map of every test room from each fine-tuned model's single-view and fused
# probabilities (tracked poses, and the true ones for MVCNet-MaxPool), score the maps
# (and the keyframe vote, the 3D baseline without fusion) on the rooms' true meshes by
# the ScanNet 3D benchmark's rules, and print their tables. Everything goes to runs/demo/
# (replaced on every run). 576 s on 2 CPU cores after the build (2026-12-18, 79cd049;
# the maps 77 s of it); scripts/study.sh runs the full comparison.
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
  probabilities=()  # the mapped models keep their class probabilities for mvcnet-map
  [ "$model" = start ] || probabilities=(--probabilities)
  "$bin/mvcnet-fuse" --model "$out/$model/model.pt" --sequences "$out/track" --split test \
    --out "$out/$model/fused" --views 50 "${probabilities[@]}"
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
stamp "the semantic 3D maps of the 32 test rooms (mvcnet-map --split test, configs/map.yaml)"
map_rows=()
bench_rows=()
map_run() {  # name, sequences, source, out
  "$bin/mvcnet-map" --config configs/map.yaml --fused "$out/$model/fused" --sequences "$2" \
    --split test --source "$3" --out "$4" --evaluate --no-progress >"$4.log" 2>&1 ||
    { cat "$4.log"; exit 1; }
  map_rows+=("$(tail -n 1 "$4/scores.md" | sed "s/^|/| $1 |/")")
  while IFS= read -r row; do bench_rows+=("$(echo "$row" | sed "s/^|/| $1 |/")"); done \
    < <(tail -n 2 "$4/benchmark.md")
}
for model in fusenet_sf3 mvcnet_maxpool; do
  name=$([ "$model" = fusenet_sf3 ] && echo FuseNet-SF3 || echo MVCNet-MaxPool)
  for source in single fused; do
    map_run "$name" "$out/track" "$source" "$out/$model/map_$source"
  done
done
model=mvcnet_maxpool
for source in single fused; do  # the same probabilities, integrated with the true poses
  map_run MVCNet-MaxPool "$out/synth" "$source" "$out/mvcnet_maxpool/map_${source}_true_poses"
done
room=$(sed -n 's/^test: \[\([^],]*\).*/\1/p' "$out/synth/splits.yaml")
cp "$out/mvcnet_maxpool/map_fused/$room/map.png" "$out/map.png"
stamp "the map tables"
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
{
  echo "Command: bash scripts/demo.sh. Date: $(date -u +%F). Commit: $commit."
  echo "The 32 test rooms; map scores over all of them (the row 'all' of each scores.md)."
  echo
  head -n 2 "$out/mvcnet_maxpool/map_fused_true_poses/scores.md" |
    sed '1s/^|/| model |/; 2s/^|/|---|/'
  printf '%s\n' "${map_rows[@]}"
  echo
  echo "ScanNet 3D benchmark rules: the true meshes' vertices (mesh_dense.ply), one confusion"
  echo "matrix over the 32 rooms, IoU (%); 'keyframe vote': each vertex labelled by the most"
  echo "keyframes' own labels where they see it."
  echo
  head -n 2 "$out/mvcnet_maxpool/map_fused_true_poses/benchmark.md" |
    sed '1s/^|/| model |/; 2s/^|/|---|/'
  printf '%s\n' "${bench_rows[@]}"
} >"$out/map_results.md"
echo
cat "$out/map_results.md"
echo
echo "mvcnet-eval on the files the map wrote (MVCNet-MaxPool, fused, tracked poses):"
"$bin/mvcnet-eval" --vertex-pred "$out/mvcnet_maxpool/map_fused/vertex_labels" \
  --vertex-gt "$out/mvcnet_maxpool/map_fused/vertex_labels_gt" | sed -n '3,5p'

cat <<EOT

Pictures: $out/synth/preview.png (the data), $out/<model>/curves.png (training),
$out/<model>/fused/color/ (single-view, fused and ground-truth labels in the paper's
colours), $out/<model>/eval/errors/ and confusion_*.png, $out/results/comparison.png (the table),
$out/<model>/map_{single,fused}/<room>/map.png (the 3D maps; map.ply opens in MeshLab/Open3D);
tables: $out/results/comparison.md, $out/map_results.md and $out/<model>/eval/report.md. Consistency: the share of
keyframe pixels labelled as the network labels the same surface point in the fused views.
Total: $(( $(date +%s) - start )) s.
EOT
