#!/usr/bin/env bash
# Data-parallel training on this machine, side by side in one run: images/s of one
# process with 2 threads against 2 processes (mvcnet-train --nproc 2) with 1 thread each,
# for the width-0.25 model at 160x120 and the full-width model at 320x240, and the share
# of a 2-process step spent averaging gradients (all-reduce), with synchronised batch
# norm and without (`_nosync`: each process normalises its own 3 images). Each case runs REPS times
# (default 2; the machine is shared: the table gives the range). Results:
# build/bench/dist.json and the printed table (docs/distributed.md).
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
reps="${REPS:-2}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mvcnet-train mvcnet-synth
work="$build/bench/dist"
rm -rf "$work"
mkdir -p "$work"
"$build/bin/mvcnet-synth" --out "$work/world" --scenes 4 --frames 60 --width 320 --height 240 \
  --seed 1 --keyframe-every 15 --radius 10 >/dev/null 2>&1

# case: name variant width W H iterations log_every sync_bn
run_case() {
  local name=$1 variant=$2 width=$3 W=$4 H=$5 iterations=$6 log_every=$7 sync_bn=$8
  local multi=$([ "$variant" = mono ] && echo 0 || echo 2)
  local spb=$([ "$variant" = mono ] && echo 6 || echo 2)
  for rep in $(seq 1 "$reps"); do
    for layout in "1 2" "2 1"; do
      set -- $layout
      local out="$work/${name}_p$1_r$rep"
      cat > "$out.yaml" <<YAML
base: $PWD/configs/base.yaml
run: {name: $name, output: $out}
model: {variant: $variant, width: $width, sync_bn: $sync_bn}
data: {width: $W, height: $H, train: [$PWD/$work/world], sequences_per_batch: $spb, frames_per_sequence: $multi, workers: 2}
train: {iterations: $iterations, log_every: $log_every, checkpoint_every: 1000000, threads: $2}
YAML
      echo "$name: $1 process(es) x $2 thread(s), repetition $rep" >&2
      "$build/bin/mvcnet-train" --config "$out.yaml" --no-progress --nproc "$1" > "$out.log" 2>&1 ||
        { cat "$out.log"; exit 1; }
    done
  done
}
run_case small_mono mono 0.25 160 120 24 6 true
run_case small_mono_nosync mono 0.25 160 120 24 6 false
run_case small_maxpool maxpool 0.25 160 120 24 6 true
run_case small_maxpool_nosync maxpool 0.25 160 120 24 6 false
run_case full_maxpool maxpool 1.0 320 240 6 2 true
/usr/bin/python3 tests/bench/summarize_dist.py "$work" "$build/bench/dist.json"
