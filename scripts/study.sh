#!/usr/bin/env bash
# The paper's comparison at CPU scale (README, "The study"): one synthetic world, tracked
# with the dense odometry; one shared pretraining (configs/study/pretrain.yaml, the
# stand-in for the paper's ImageNet initialisation); FuseNet-SF3, MVCNet-Mono, -Augment,
# -Bayesian and -MaxPool fine-tuned from it for the same iterations with 3 seeds each
# (seed = training order and dropout); every run fused over the test keyframes and
# evaluated (single view, fused, multi-view consistency). Seed 0 is also fused with the
# true poses, and the multi-view variants trained on them, to show what tracking error
# costs. Tables in runs/study/results.md (+ .json), the chart in runs/study/results.png.
#
# Resumable: a killed study continues where it stopped. Finished steps are kept (a
# training run with summary.json, a fusion with summary.json, an evaluation with
# report.json); a training run that has a checkpoint resumes from it exactly; anything
# else half done is redone. The protocol is fixed in configs/study/ and here; change it
# and remove runs/study to start over. About 60 minutes on 2 CPU cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${BUILD_DIR:-build}"
out=runs/study
seeds=(0 1 2)
variants=(fusenet_sf3 mvcnet_mono mvcnet_augment mvcnet_bayesian mvcnet_maxpool)
declare -A method=([fusenet_sf3]=FuseNet-SF3 [mvcnet_mono]=MVCNet-Mono
  [mvcnet_augment]=MVCNet-Augment [mvcnet_bayesian]=MVCNet-Bayesian
  [mvcnet_maxpool]=MVCNet-MaxPool)
# Variants whose training uses the poses (multi-view batches); the single-view ones
# train on keyframes alone, so their true-pose fusion reuses the seed-0 model.
multi_view=" mvcnet_augment mvcnet_bayesian mvcnet_maxpool "
start=$(date +%s)
steps_total=$(( 3 + ${#variants[@]} * ${#seeds[@]} + ${#variants[@]} ))
steps_done=0 worked=0
# The ETA: the fine-tuning runs and fusions still to do, at the mean time of those this
# invocation did (kept ones cost nothing; the pretraining, 3x longer, is left out).
tunes_left=$(( ${#variants[@]} * ${#seeds[@]} + 3 )) fusions_left=$(( ${#variants[@]} * ${#seeds[@]} + ${#variants[@]} ))
tunes_timed=0 tune_seconds=0 fusions_timed=0 fusion_seconds=0
eta() {
  if [ "$tunes_timed" -gt 0 ] && [ "$fusions_timed" -gt 0 ]; then
    echo ", ETA $(( tunes_left * tune_seconds / tunes_timed + fusions_left * fusion_seconds / fusions_timed )) s"
  fi
}
begin() {
  worked=0
  echo
  echo "== [$(( $(date +%s) - start )) s, step $((steps_done + 1))/${steps_total}$(eta)] $*"
}
end() {
  steps_done=$((steps_done + 1))
  [ "$worked" = 1 ] || echo "kept (finished before)"
}

cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mvcnet-synth mvcnet-track mvcnet-train mvcnet-fuse mvcnet-eval
bin="$build/bin"
mkdir -p "$out"

# The world and its tracking: the demo's (scripts/demo.sh), so that the study's
# pretrained network is the demo's.
begin "synthetic world: 160 rooms x 18 frames, 160x120 (120 train / 40 test rooms), seed 1"
if [ ! -f "$out/synth/.complete" ]; then
  rm -rf "$out/synth"
  "$bin/mvcnet-synth" --out "$out/synth" --scenes 160 --frames 18 --width 160 --height 120 \
    --keyframe-every 6 --radius 6 --seed 1 --preview >"$out/synth.log" 2>&1 ||
    { tail -20 "$out/synth.log"; exit 1; }
  touch "$out/synth/.complete"
  worked=1
fi
end
begin "tracking every scene with the dense RGB-D odometry"
if [ ! -f "$out/track/.complete" ]; then
  rm -rf "$out/track"
  MVCNET_BIN="$bin" scripts/track_dataset.sh "$out/synth" "$out/track" --keyframe-every 6 \
    --radius 6 >"$out/track.log" 2>&1 || { tail -20 "$out/track.log"; exit 1; }
  touch "$out/track/.complete"
  worked=1
fi
end

# train CONFIG RUN [--set KEY=VALUE...]: a finished run is kept, a checkpointed one
# resumed exactly, anything else started afresh.
train() {
  local config=$1 run=$2
  shift 2
  local t0
  t0=$(date +%s)
  [ "$run" = "$out/pretrain" ] || tunes_left=$((tunes_left - 1))
  [ -f "$run/summary.json" ] && return
  local resume=()
  if [ -f "$run/checkpoints/last.pt" ]; then
    resume=(--resume)
    echo "resuming $run"
  else
    rm -rf "$run"
  fi
  mkdir -p "$(dirname "$run")"
  "$bin/mvcnet-train" --config "$config" --set "run.output=$run" "$@" "${resume[@]}" \
    --no-progress >"$run.train.log" 2>&1 || { tail -20 "$run.train.log"; exit 1; }
  grep -h "iterations in" "$run.train.log" | sed "s/^.*\] /  /" || true
  worked=1
  if [ "$run" != "$out/pretrain" ]; then
    tunes_timed=$((tunes_timed + 1)) tune_seconds=$((tune_seconds + $(date +%s) - t0))
  fi
}

# fuse_and_eval RUN SEQUENCES NAME FOLDER: RUN's model fused over the test keyframes of
# SEQUENCES into RUN/FOLDER, evaluated as NAME into RUN/FOLDER.eval.
fuse_and_eval() {
  local run=$1 sequences=$2 name=$3 folder=$4
  local fused="$run/$folder" report="$run/$folder.eval" t0 did=0
  t0=$(date +%s)
  fusions_left=$((fusions_left - 1))
  if [ ! -f "$fused/summary.json" ]; then
    rm -rf "$report"
    "$bin/mvcnet-fuse" --model "$run/model.pt" --sequences "$sequences" --split test \
      --out "$fused" --views 50 >"$fused.log" 2>&1 || { tail -20 "$fused.log"; exit 1; }
    worked=1 did=1
  fi
  if [ ! -f "$report/report.json" ]; then
    "$bin/mvcnet-eval" --pred "$fused" --gt "$fused/gt" --name "$name" --out "$report" \
      --no-error-maps >"$report.log" 2>&1 || { tail -20 "$report.log"; exit 1; }
    worked=1 did=1
    grep -h "single\|fused" "$report.log" | grep "%" || true
  fi
  if [ "$did" = 1 ]; then
    fusions_timed=$((fusions_timed + 1)) fusion_seconds=$((fusion_seconds + $(date +%s) - t0))
  fi
}

begin "pretraining (configs/study/pretrain.yaml)"
train configs/study/pretrain.yaml "$out/pretrain"
end

tracked_reports=()
for seed in "${seeds[@]}"; do
  for v in "${variants[@]}"; do
    run="$out/$v/seed$seed"
    begin "${method[$v]}, seed $seed: fine-tuning (configs/study/$v.yaml), fusing, evaluating"
    train "configs/study/$v.yaml" "$run" --set "train.seed=$seed"
    fuse_and_eval "$run" "$out/track" "${method[$v]}" fused
    end
    tracked_reports+=("$run/fused.eval/report.json")
  done
done

# Seed 0 with the true poses: the multi-view variants trained on the true-pose sequences
# (mvcnet-synth's own), and every model fused with them.
seed0_reports=()
for v in "${variants[@]}"; do
  run="$out/$v/seed0"
  begin "${method[$v]}, seed 0, true poses"
  if [[ "$multi_view" == *" $v "* ]]; then
    run="$out/$v/true_poses_seed0"
    train "configs/study/$v.yaml" "$run" --set "train.seed=0" --set "data.train=[$out/synth]"
  fi
  fuse_and_eval "$run" "$out/synth" "${method[$v]} (true poses)" fused_true_poses
  end
  seed0_reports+=("$out/$v/seed0/fused.eval/report.json" "$run/fused_true_poses.eval/report.json")
done

echo
echo "== [$(( $(date +%s) - start )) s] results"
"$bin/mvcnet-eval" --compare "${tracked_reports[@]}" --out "$out/results_tracked.md" \
  --json "$out/results_tracked.json" --chart "$out/results.png" >/dev/null
"$bin/mvcnet-eval" --compare "${seed0_reports[@]}" --out "$out/results_poses.md" \
  --json "$out/results_poses.json" >/dev/null
{
  echo "# The study (scripts/study.sh)"
  echo
  echo "Commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown), $(date -u +%F)."
  echo "Test keyframes of the 40 unseen rooms, 13 classes, %; poses from the dense odometry."
  echo
  cat "$out/results_tracked.md"
  echo
  echo "## Seed 0: odometry poses against the true poses"
  echo
  cat "$out/results_poses.md"
  echo
  # "RPE per frame 8.37 mm / 0.551 deg, ..." for each scene: the mean and range.
  grep -h "chained: RPE per frame" "$out/track.log" |
    sed 's/.*RPE per frame \([0-9.]*\) mm \/ \([0-9.]*\) deg.*/\1 \2/' |
    awk '{ n++; t += $1; r += $2; if (n == 1 || $1 < lo) lo = $1; if ($1 > hi) hi = $1 }
      END { if (n) printf "Tracking, %d scenes: RPE per frame %.2f mm on average (%.2f to %.2f), %.3f deg on average.\n", n, t / n, lo, hi, r / n }' || true
} >"$out/results.md.tmp"
mv "$out/results.md.tmp" "$out/results.md"
cat "$out/results.md"
echo
echo "Chart: $out/results.png. Total: $(( $(date +%s) - start )) s."
