#!/usr/bin/env bash
# Tracks every scene of a dataset folder in the TUM layout (mvcnet-synth or
# mvcnet-prepare-nyu output) with the pose module, into OUT/<scene>/ (sequence files
# with DVO poses, trajectory.txt, summary.json, and evaluation.json / trajectory.png
# where the scene has ground truth), and copies the dataset's splits.yaml, so that the
# training configs select the same scenes by split.
# Usage: scripts/track_dataset.sh DATA OUT [--keyframe-every K] [more mvcnet-track options]
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 DATA OUT [mvcnet-track options]" >&2
  exit 2
fi
data=$1 out=$2
shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
track=${MVCNET_BIN:-$root/build/bin}/mvcnet-track
[ -x "$track" ] || { echo "$track not built (cmake --build build)" >&2; exit 1; }
mkdir -p "$out"
# Scenes are tracked MVCNET_TRACK_JOBS at a time (default: the cores), one thread each:
# a scene of a few dozen frames spends much of its time starting up and writing, which
# one thread per scene keeps the cores busy through. Each scene's log is printed whole,
# in scene order.
jobs=${MVCNET_TRACK_JOBS:-$(nproc)}
if ! [[ "$jobs" =~ ^[1-9][0-9]*$ ]]; then
  echo "MVCNET_TRACK_JOBS must be a positive number, got '$jobs'" >&2
  exit 2
fi
per_job=()
if [ "$jobs" -gt 1 ] && [[ " $* " != *" --threads "* && " $* " != *" --threads="* ]]; then
  per_job=(--threads 1)
fi
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
scenes=()
for scene in "$data"/*/; do
  scene=${scene%/}
  [ -f "$scene/rgb.txt" ] || continue
  name=$(basename "$scene")
  scenes+=("$name")
  args=(--tum "$scene" --out "$out/$name" --config "$root/configs/track.yaml")
  # The dataset's keyframe list (mvcnet-prepare-nyu, mvcnet-synth --sparse-labels: the
  # labelled frames), unless the command line chooses keyframes itself.
  if [ -f "$scene/keyframes.txt" ] && [[ " $* " != *" --keyframe-every "* && " $* " != *" --keyframe-every="* && " $* " != *" --keyframes "* ]]; then
    args+=(--keyframes "$scene/keyframes.txt")
  fi
  [ -f "$scene/groundtruth.txt" ] && args+=(--evaluate)
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  ( rc=0; "$track" "${args[@]}" "${per_job[@]}" "$@" >"$logs/$name.log" 2>&1 || rc=$?
    echo "$rc" >"$logs/$name.rc" ) &
done
wait
n=${#scenes[@]}
[ "$n" -gt 0 ] || { echo "$data: no scene folders (with rgb.txt)" >&2; exit 1; }
failed=()
for name in "${scenes[@]}"; do
  cat "$logs/$name.log"
  [ "$(cat "$logs/$name.rc" 2>/dev/null || echo 1)" = 0 ] || failed+=("$name")
done
if [ "${#failed[@]}" -gt 0 ]; then
  echo "tracking failed for ${#failed[@]} scene(s) of $data (their logs above): ${failed[*]}" >&2
  exit 1
fi
[ -f "$data/splits.yaml" ] && cp "$data/splits.yaml" "$out/splits.yaml"
echo "tracked $n scenes of $data into $out"
