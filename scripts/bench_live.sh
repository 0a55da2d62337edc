#!/usr/bin/env bash
# mvcnet-live beside the offline tools on the same streams (scripts/bench.sh live calls
# this; docs/live.md has the table). On each stream:
#   live at 30 Hz (--rate 1): tracking every frame? the share segmented, latencies;
#   live as fast as possible (--rate 0): the real-time factor it could sustain;
#   the offline chain mvcnet-track (graph off) + mvcnet-fuse + mvcnet-map, timed;
# and on the labelled synthetic stream the maps' scores (mvcnet-map --evaluate; the live
# map read back with --resume, nothing added to it).
# Streams: a synthetic room at 160x120 (300 frames, 10 s) and the TUM samples fr1_rpy (60
# frames) and fr1_desk (11 frames) at 640x480, with the demo's MVCNet-MaxPool (96x72, a
# quarter of VGG16's width; LIVE_MODEL overrides); a synthetic room at 320x240 (90 frames) with an
# untrained full-width FuseNet at 320x240 (timing only).
# Usage: bash scripts/bench_live.sh BUILD_DIR THREADS (LIVE_STREAMS="synth160 ..." picks streams)
set -euo pipefail
cd "$(dirname "$0")/.."
build="$1" threads="$2"
bin="$build/bin" out="$build/bench/live"
model="${LIVE_MODEL:-runs/demo/mvcnet_maxpool/model.pt}"
if [[ ! -f "$model" ]]; then
  echo "scripts/bench_live.sh: $model is missing: run bash scripts/demo.sh first (or set LIVE_MODEL)" >&2
  exit 2
fi
rm -rf "$out"
mkdir -p "$out"
now() { date +%s.%N; }
log() { echo "$@" >&2; }

"$bin/mvcnet-synth" --out "$out/world160" --scenes 1 --frames 300 --width 160 --height 120 \
  --seed 7 --test-fraction 0 --dense-mesh none >"$out/synth160.log" 2>&1
"$bin/mvcnet-synth" --out "$out/world320" --scenes 1 --frames 90 --width 320 --height 240 \
  --seed 7 --test-fraction 0 --dense-mesh none >"$out/synth320.log" 2>&1
"$build/bin/mvcnet_bench_live_model" --width 1.0 --image-width 320 --image-height 240 \
  --out "$out/full_width_320.pt" >&2

offline() {  # NAME STREAM MODEL K: the offline chain, each tool timed
  local name="$1" stream="$2" m="$3" k="$4" dir="$out/$1/offline" t0 t1 t2 t3
  mkdir -p "$dir"
  t0=$(now)
  "$bin/mvcnet-track" --tum "$stream" --out "$dir/track/scene" --keyframe-every "$k" \
    --set tracker.graph.enabled=false --threads "$threads" --no-progress >"$dir/track.log" 2>&1
  t1=$(now)
  "$bin/mvcnet-fuse" --model "$m" --sequences "$dir/track" --out "$dir/fused" --views 50 \
    --probabilities --threads "$threads" --no-progress >"$dir/fuse.log" 2>&1
  t2=$(now)
  local evaluate=()
  [[ -f "$stream/mesh.ply" ]] && evaluate=(--evaluate)
  "$bin/mvcnet-map" --fused "$dir/fused" --sequences "$dir/track" --out "$dir/map" \
    "${evaluate[@]}" --threads "$threads" --no-progress >"$dir/map.log" 2>&1
  t3=$(now)
  printf '{"track_s": %s, "fuse_s": %s, "map_s": %s}\n' "$(awk "BEGIN{print $t1 - $t0}")" \
    "$(awk "BEGIN{print $t2 - $t1}")" "$(awk "BEGIN{print $t3 - $t2}")" >"$dir/times.json"
}

live() {  # NAME STREAM MODEL CASE ARGS...: one mvcnet-live run (and its map scored)
  local name="$1" stream="$2" m="$3" case="$4"
  shift 4
  local dir="$out/$name/$case"
  mkdir -p "$dir"
  log "== $name: mvcnet-live $case $*"
  "$bin/mvcnet-live" --tum "$stream" --model "$m" --out "$dir/scene" --no-progress \
    --keyframe-every "$k" --snapshot-every 5 "$@" >"$dir/live.log" 2>&1
  tail -1 "$dir/live.log" >&2
  if [[ -f "$stream/mesh.ply" ]]; then
    "$bin/mvcnet-map" --fused "$dir/scene/fused" --sequences "$dir/scene" \
      --resume "$dir/scene/volume.mvcmap" --evaluate --out "$dir/eval" --threads "$threads" \
      --no-progress >"$dir/eval.log" 2>&1
  fi
}

for name in ${LIVE_STREAMS:-synth160 tum_fr1_rpy tum_fr1_desk synth320}; do
  case "$name" in
    synth160) stream="$out/world160/scene_000" m="$model" k=30 ;;
    synth320) stream="$out/world320/scene_000" m="$out/full_width_320.pt" k=30 ;;
    tum_fr1_rpy) stream=../shared/data/tum_fr1_rpy_400 m="$model" k=30 ;;
    tum_fr1_desk) stream=../shared/data/tum_fr1_desk_9 m="$model" k=10 ;;  # 11 frames: keyframe 5
  esac
  if [[ ! -d "$stream" ]]; then
    log "== $name: $stream is missing, left out"
    continue
  fi
  log "== $name: the offline tools"
  offline "$name" "$stream" "$m" "$k"
  live "$name" "$stream" "$m" rate1_threads1 --rate 1 --threads 1
  live "$name" "$stream" "$m" rate1_threads2 --rate 1 --threads 2
  live "$name" "$stream" "$m" rate0_threads1 --rate 0 --threads 1
  live "$name" "$stream" "$m" rate0_threads2 --rate 0 --threads 2
  if [[ "$name" == synth160 ]]; then
    live "$name" "$stream" "$m" deterministic --deterministic --threads "$threads"
    live "$name" "$stream" "$m" deterministic_aligned --deterministic --threads "$threads" \
      --set live.view_poses=aligned
  fi
done
/usr/bin/python3 tests/bench/summarize_live.py "$out"
