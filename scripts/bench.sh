#!/usr/bin/env bash
# Builds and runs the benchmarks (not part of the test suite). Results are printed and
# written as JSON under build/bench/.
#
# The ops benchmark runs twice: with glibc's default allocator settings, where every
# tensor above 32 MiB is a fresh mmap and its first touch costs page faults, and with
# MALLOC_MMAP_THRESHOLD_ raised so freed memory is reused, as a long training run with
# jemalloc/tcmalloc (or these variables) would. Both peers see the same setting.
#
# Usage: bash scripts/bench.sh [ops] [data] [odometry] [fuse] [train] [map] [map_house] [dist_float32] [live]
# (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMVCNET_BUILD_BENCH=ON >/dev/null
mkdir -p "$build/bench"
threads="${BENCH_THREADS:-2}"

reuse_env=(env MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=17179869184)
run_case() {  # each case in its own process: its allocator setting and peak memory are its own
  echo "$@" >&2
  "$@" | tee -a "$results.tmp"
}

bench_ops() {
  cmake --build "$build" --target mvcnet_bench_ops
  echo "== ops, default glibc allocator =="
  "$build/bin/mvcnet_bench_ops" --threads "$threads" --reps 11 --json "$build/bench/ops_default_alloc.json"
  echo
  echo "== ops, allocator reusing freed memory (MALLOC_MMAP_THRESHOLD_=4G) =="
  MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=17179869184 \
    "$build/bin/mvcnet_bench_ops" --threads "$threads" --reps 11 --json "$build/bench/ops_reuse_alloc.json"
}

bench_data() {
  echo
  echo "== data: synthetic world and loader =="
  cmake --build "$build" --target mvcnet_bench_data
  "$build/bin/mvcnet_bench_data" --threads "$threads" --json "$build/bench/data.json"
}

bench_odometry() {
  echo
  echo "== odometry: ours (joint, dvo) vs OpenCV RgbdOdometry / RgbdICPOdometry / FastICPOdometry and Open3D (640x480, frame to frame) =="
  cmake --build "$build" --target mvcnet_bench_odometry
  "$build/bin/mvcnet_bench_odometry" --threads "$threads" --data ../shared/data --json "$build/bench/odometry.json"
}

bench_fuse() {
  echo
  echo "== mvcnet-fuse: keyframes/s with 50 views at 320x240, plain PyTorch beside it =="
  # "plain, default": mvcnet-fuse before issue 15; "frozen, reuse": as users run it now.
  cmake --build "$build" --target mvcnet_bench_fuse
  results="$build/bench/fuse.jsonl"
  : > "$results.tmp"
  for width in 1.0 0.25; do
    for setting in "plain default" "plain reuse" "frozen default" "frozen reuse"; do
      set -- $setting
      run_case "$build/bin/mvcnet_bench_fuse" --width "$width" --graph "$1" --alloc "$2" \
        --threads "$threads"
    done
    keyframes=$([ "$width" = 1.0 ] && echo 1 || echo 2)  # as many as mvcnet_bench_fuse fuses
    run_case /usr/bin/python3 tests/bench/fusion_pytorch.py "$width" eager "$threads" "$keyframes"
    for mode in frozen onednn; do
      run_case "${reuse_env[@]}" /usr/bin/python3 tests/bench/fusion_pytorch.py "$width" "$mode" \
        "$threads" "$keyframes"
    done
  done
  mv "$results.tmp" "$results"
  /usr/bin/python3 tests/bench/summarize_fuse.py "$results"
}

bench_train() {
  echo
  echo "== training step: 6 images per step (Mono: 6 single views; multi-view: 2 x (1 + 2)) =="
  # "contiguous reuse": mvcnet-train as users run it; "contiguous default": before issue 15;
  # "channels_last reuse": the train.memory_format option.
  cmake --build "$build" --target mvcnet_bench_train
  results="$build/bench/train.jsonl"
  : > "$results.tmp"
  for size in "1.0 240 320 2" "0.25 120 160 3"; do
    set -- $size
    w=$1 h=$2 iw=$3 steps=$4
    for variant in mono augment bayesian maxpool; do
      run_case "$build/bin/mvcnet_bench_train" --case "$variant" --width "$w" --height "$h" \
        --image-width "$iw" --steps "$steps" --threads "$threads" \
        --memory-format contiguous --alloc reuse
    done
    for variant in mono maxpool; do
      for setting in "contiguous default" "channels_last reuse"; do
        set -- $setting
        run_case "$build/bin/mvcnet_bench_train" --case "$variant" --width "$w" --height "$h" \
          --image-width "$iw" --steps "$steps" --threads "$threads" --memory-format "$1" --alloc "$2"
      done
    done
    run_case /usr/bin/python3 tests/bench/fusenet_pytorch.py "$w" "$h" "$iw" "$steps" "$threads" \
      contiguous
    run_case "${reuse_env[@]}" /usr/bin/python3 tests/bench/fusenet_pytorch.py "$w" "$h" "$iw" \
      "$steps" "$threads" channels_last
  done
  mv "$results.tmp" "$results"
  /usr/bin/python3 tests/bench/summarize_train.py "$results"
}

bench_map() {
  echo
  echo "== mvcnet-map: integration per keyframe at 320x240 against Open3D's colour TSDF integrations =="
  cmake --build "$build" --target mvcnet_bench_map
  for run in 1 2 3; do  # three processes: the machine is shared, the ranges are over runs
    "$build/bin/mvcnet_bench_map" --threads "$threads" --reps 3 --json "$build/bench/map_$run.json"
  done
}

bench_map_house() {
  echo
  echo "== mvcnet-map at scale: a house of 24 synthetic rooms, 384 keyframes at 320x240 (ms per keyframe at the start and the end, memory after each room) =="
  cmake --build "$build" --target mvcnet_bench_map_house
  "$build/bin/mvcnet_bench_map_house" --threads "$threads" --json "$build/bench/map_house.json"
  # The control: the same rooms at the same places, last first. A room's time in the two
  # runs tells the room's own cost from what the map's size adds (JSON: per_room).
  echo
  "$build/bin/mvcnet_bench_map_house" --threads "$threads" --reverse \
    --json "$build/bench/map_house_reverse.json"
}

bench_dist_float32() {
  echo
  echo "== float32 drift: 2 processes x 3 images vs 1 x 6, and 1 process with 2 threads vs 1 (10 SGD steps; measured, not asserted) =="
  # The tests assert the float64 equivalence (Variants/TwoRanksOfThree.*); in float32 the
  # same comparison is limited by float32 itself, which this measures beside its peer.
  cmake --build "$build" --target mvcnet_bench_dist_drift
  "$build/bin/mvcnet_bench_dist_drift" --bin "$build/bin" \
    --json "$build/bench/dist_float32.json"
}

bench_live() {
  echo
  echo "== mvcnet-live beside the offline tools on the same streams (needs the demo's model: bash scripts/demo.sh) =="
  cmake --build "$build" --target mvcnet-live mvcnet-synth mvcnet-track mvcnet-fuse mvcnet-map \
    mvcnet_bench_live_model
  bash scripts/bench_live.sh "$build" "$threads"
}

sections=("$@")
[[ ${#sections[@]} -gt 0 ]] || sections=(ops data odometry fuse train map map_house dist_float32 live)
for section in "${sections[@]}"; do
  case "$section" in
    ops | data | odometry | fuse | train | map | map_house | dist_float32 | live) "bench_$section" ;;
    *) echo "scripts/bench.sh: unknown section '$section' (ops data odometry fuse train map map_house dist_float32 live)" >&2; exit 2 ;;
  esac
done
