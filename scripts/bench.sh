#!/usr/bin/env bash
# Builds and runs the benchmarks (not part of the test suite). Results are printed and
# written as JSON under build/bench/.
#
# The ops benchmark runs twice: with glibc's default allocator settings, where every
# tensor above 32 MiB is a fresh mmap and its first touch costs page faults, and with
# MALLOC_MMAP_THRESHOLD_ raised so freed memory is reused, as a long training run with
# jemalloc/tcmalloc (or these variables) would. Both peers see the same setting.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mvcnet_bench_ops
mkdir -p "$build/bench"
threads="${BENCH_THREADS:-2}"

echo "== ops, default glibc allocator =="
"$build/bin/mvcnet_bench_ops" --threads "$threads" --reps 11 --json "$build/bench/ops_default_alloc.json"
echo
echo "== ops, allocator reusing freed memory (MALLOC_MMAP_THRESHOLD_=4G) =="
MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=17179869184 \
  "$build/bin/mvcnet_bench_ops" --threads "$threads" --reps 11 --json "$build/bench/ops_reuse_alloc.json"

echo
echo "== data: synthetic world and loader =="
cmake --build "$build" --target mvcnet_bench_data
"$build/bin/mvcnet_bench_data" --threads "$threads" --json "$build/bench/data.json"

echo
echo "== odometry: ours vs OpenCV RgbdOdometry / RgbdICPOdometry (640x480, frame to frame) =="
cmake --build "$build" --target mvcnet_bench_odometry
"$build/bin/mvcnet_bench_odometry" --threads "$threads" --data ../shared/data --json "$build/bench/odometry.json"

echo
echo "== mvcnet-fuse: keyframes/s with 50 views at 320x240 =="
cmake --build "$build" --target mvcnet_bench_fuse
"$build/bin/mvcnet_bench_fuse" --threads "$threads" --json "$build/bench/fuse.json"

echo
echo "== training step: 6 images per step (Mono: 6 single views; multi-view: 2 x (1 + 2)) =="
cmake --build "$build" --target mvcnet_bench_train
results="$build/bench/train.jsonl"
: > "$results.tmp"
run_case() {  # each case in its own process, so that its peak memory is its own
  echo "$@" >&2
  "$@" | tee -a "$results.tmp"
}
for size in "1.0 240 320 2" "0.25 120 160 3"; do
  set -- $size
  for variant in mono augment bayesian maxpool; do
    run_case "$build/bin/mvcnet_bench_train" --case "$variant" --width "$1" --height "$2" \
      --image-width "$3" --steps "$4" --threads "$threads"
  done
  run_case /usr/bin/python3 tests/bench/fusenet_pytorch.py "$1" "$2" "$3" "$4" "$threads"
done
mv "$results.tmp" "$results"
/usr/bin/python3 tests/bench/summarize_train.py "$results"
