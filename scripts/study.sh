#!/usr/bin/env bash
# The paper's comparison at CPU scale, protocol v2 (docs/study.md; issue 28). Fixed in
# this file and configs/study/ before any of its results existed:
#
# - Worlds (mvcnet-synth, 160x120):
#   * start: seed 0, 160 rooms x 18 frames, labels on every frame: the starting
#     network's world, sharing no room with the others (the paper's ImageNet);
#   * sparse (the main condition): seed 2, 128 rooms x 61 frames, a labelled keyframe
#     every 30 frames (2 per room) and the 15 frames on either side as its unlabelled
#     views (--sparse-labels); 80 training, 16 validation, 32 test rooms; tracked with
#     the dense odometry;
#   * dense (second condition, full study only): the same rooms and images, labels on
#     every frame and a keyframe every 6 (10 per room, views within 6 frames).
# - The starting network: MVCNet-Mono trained on the start world (configs/study/start.yaml),
#   scored like every other model.
# - The main comparison: FuseNet-SF3, MVCNet-Mono, -Augment, -Bayesian, -MaxPool, each
#   fine-tuned from the starting network with its paper settings, batch norm frozen,
#   trained to convergence on the validation rooms (mIoU every 100 iterations, stop
#   after 4 without a gain above 0.5 points, best weights, cap 2000); seeds 0, 1, 2.
# - Ablations (seed 0, one key each): model.batch_norm=batch (FuseNet-SF3, MaxPool);
#   model.keyframe_loss=true (Bayesian, MaxPool); data.sequences_per_batch=2
#   (FuseNet-SF3: single view with the multi-view batch's 2 scenes); protocol v1's
#   schedule, 600 iterations, lr halved at 300, the last weights (FuseNet-SF3, MaxPool);
#   and the dense world (FuseNet-SF3 and MaxPool: the budget's choice).
# - Every model fused with up to 50 views per test keyframe (64 keyframes of the 32 test
#   rooms; the dense condition's models on the same keyframes and views) and evaluated;
#   scripts/study_report.py gives the tables, the four claims with 95% bootstrap
#   intervals (seeds and test keyframes) and their verdicts.
#
# Usage: bash scripts/study.sh [--quick] [--report-only]
#   --quick        seed 0 and the main comparison only (about 20 minutes on 2 cores); the
#                  same result files, from what it ran. A later full run keeps its runs.
#   --report-only  the result files from the runs finished so far; trains nothing.
# Results: runs/study/results.{json,md}, claims.json, results.png, manifest.json.
#
# Resumable: a killed study continues where it stopped. Finished steps are kept (a world
# with .complete, a training run with summary.json, a fusion with summary.json, an
# evaluation with report.json); a training run with a checkpoint resumes from it exactly;
# anything else half done is redone. Change the protocol and remove runs/study to start
# over.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0 report_only=0
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    --report-only) report_only=1 ;;
    *) echo "scripts/study.sh: unknown argument '$arg' (known: --quick, --report-only)" >&2; exit 2 ;;
  esac
done
build="${BUILD_DIR:-build}"
out=runs/study  # configs/study/ name these folders
seeds=(0 1 2)
[ "$quick" = 1 ] && seeds=(0)
variants=(fusenet_sf3 mvcnet_mono mvcnet_augment mvcnet_bayesian mvcnet_maxpool)
declare -A method=([fusenet_sf3]=FuseNet-SF3 [mvcnet_mono]=MVCNet-Mono
  [mvcnet_augment]=MVCNet-Augment [mvcnet_bayesian]=MVCNet-Bayesian
  [mvcnet_maxpool]=MVCNet-MaxPool)
# Ablations: name, variant, the one setting; all on seed 0 of the sparse world.
all_ablations=(
  "bn_batch fusenet_sf3 model.batch_norm=batch"
  "bn_batch mvcnet_maxpool model.batch_norm=batch"
  "keyframe_loss mvcnet_bayesian model.keyframe_loss=true"
  "keyframe_loss mvcnet_maxpool model.keyframe_loss=true"
  "two_per_step fusenet_sf3 data.sequences_per_batch=2"
  "v1_schedule fusenet_sf3 train.early_stop_patience=0 train.iterations=600 train.lr_step=300 data.val=[] data.val_split=\"\""
  "v1_schedule mvcnet_maxpool train.early_stop_patience=0 train.iterations=600 train.lr_step=300 data.val=[] data.val_split=\"\""
)
ablations=("${all_ablations[@]}")
[ "$quick" = 1 ] && ablations=()
dense_variants=(fusenet_sf3 mvcnet_maxpool)
[ "$quick" = 1 ] && dense_variants=()
synth_common=(--width 160 --height 120)
rooms=(--scenes 128 --frames 61 --val-fraction 0.125 --test-fraction 0.25 --seed 2)
sparse_world=("${rooms[@]}" --keyframe-every 30 --radius 15 --sparse-labels)
dense_world=("${rooms[@]}" --keyframe-every 6 --radius 6)

start=$(date +%s)
# Progress: steps in all, and an ETA from what this invocation measured (a fine-tuning
# with its fusion, a world with its tracking), before that from these estimates
# (2026-12-18, 2 cores).
tunes_left=$(( ${#seeds[@]} * ${#variants[@]} + ${#ablations[@]} + ${#dense_variants[@]} ))
tune_estimate=180 tunes_timed=0 tune_seconds=0
fixed_left=$(( 1 + 1 + 1 + ( ${#dense_variants[@]} > 0 ? 1 : 0 ) ))  # worlds + tracking, start
fixed_estimate=300
steps_total=$(( tunes_left + fixed_left + 1 ))
steps_done=0 worked=0
eta() {
  local per=$tune_estimate
  [ "$tunes_timed" -gt 0 ] && per=$(( tune_seconds / tunes_timed ))
  local s=$(( tunes_left * per + fixed_left * fixed_estimate ))
  printf ', ETA %dm%02ds' $(( s / 60 )) $(( s % 60 ))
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

if [ "$report_only" = 0 ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" --target mvcnet-synth mvcnet-track mvcnet-train mvcnet-fuse mvcnet-eval
fi
bin="$build/bin"
# The protocol's stamp: runs of another protocol (v1 wrote runs/study too) are not mixed
# into this one's tables.
protocol=v2
if [ -d "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ] &&
  [ "$(cat "$out/PROTOCOL" 2>/dev/null || true)" != "$protocol" ]; then
  echo "scripts/study.sh: $out holds another protocol's runs ($(cat "$out/PROTOCOL" 2>/dev/null ||
    echo 'v1, no PROTOCOL file')); move it away or remove it to run protocol $protocol" >&2
  exit 1
fi
mkdir -p "$out"
echo "$protocol" >"$out/PROTOCOL"

# world SYNTH TRACK [TRACK-ARGS...] -- SYNTH-ARGS...: mvcnet-synth into SYNTH once
# (.complete), then tracked into TRACK (unless TRACK is "-").
world() {
  local synth=$1 track=$2
  shift 2
  local track_args=()
  while [ "$1" != "--" ]; do track_args+=("$1"); shift; done
  shift
  local t0
  t0=$(date +%s)
  if [ ! -f "$synth/.complete" ]; then
    rm -rf "$synth"
    "$bin/mvcnet-synth" --out "$synth" "${synth_common[@]}" "$@" >"$synth.log" 2>&1 ||
      { tail -20 "$synth.log"; exit 1; }
    touch "$synth/.complete"
    worked=1
  fi
  if [ "$track" != - ] && [ ! -f "$track/.complete" ]; then
    rm -rf "$track"
    MVCNET_BIN="$bin" scripts/track_dataset.sh "$synth" "$track" "${track_args[@]}" \
      >"$track.log" 2>&1 || { tail -20 "$track.log"; exit 1; }
    touch "$track/.complete"
    worked=1
    grep -h "chained: RPE per frame" "$track.log" |
      sed 's/.*RPE per frame \([0-9.]*\) mm \/ \([0-9.]*\) deg.*/\1 \2/' |
      awk '{ n++; t += $1; r += $2 } END { if (n) printf "  %d scenes tracked: RPE per frame %.2f mm / %.3f deg on average\n", n, t / n, r / n }' || true
  fi
  fixed_left=$((fixed_left - 1))
  [ "$worked" = 1 ] && echo "  $(( $(date +%s) - t0 )) s"
  return 0
}

# train CONFIG RUN [--set KEY=VALUE...]: a finished run is kept, a checkpointed one
# resumed exactly, anything else started afresh.
train() {
  local config=$1 run=$2
  shift 2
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
}

# fuse_and_eval RUN SEQUENCES NAME: RUN's model fused over the test keyframes of
# SEQUENCES into RUN/fused, evaluated as NAME into RUN/fused.eval.
fuse_and_eval() {
  local run=$1 sequences=$2 name=$3
  local fused="$run/fused" report="$run/fused.eval"
  if [ ! -f "$fused/summary.json" ]; then
    rm -rf "$fused" "$report"
    "$bin/mvcnet-fuse" --model "$run/model.pt" --sequences "$sequences" --split test \
      --out "$fused" --views 50 >"$fused.log" 2>&1 || { tail -20 "$fused.log"; exit 1; }
    worked=1
  fi
  if [ ! -f "$report/report.json" ] || [ ! -f "$report/confusions.json" ]; then
    rm -rf "$report"
    "$bin/mvcnet-eval" --pred "$fused" --gt "$fused/gt" --name "$name" --out "$report" \
      --no-error-maps >"$report.log" 2>&1 || { tail -20 "$report.log"; exit 1; }
    worked=1
    grep -h "single\|fused" "$report.log" | grep "%" | sed "s/^.*\] /  /" || true
  fi
}

# tune CONFIG RUN NAME [--set ...]: fine-tune, fuse over the sparse world's test
# keyframes, evaluate; timed for the ETA.
tune() {
  local config=$1 run=$2 name=$3
  shift 3
  local t0
  t0=$(date +%s)
  train "$config" "$run" "$@"
  fuse_and_eval "$run" "$out/track" "$name"
  tunes_left=$((tunes_left - 1))
  if [ "$worked" = 1 ]; then
    tunes_timed=$((tunes_timed + 1)) tune_seconds=$((tune_seconds + $(date +%s) - t0))
  fi
}

if [ "$report_only" = 0 ]; then
  begin "the starting network's world: 160 rooms x 18 frames, labels on every frame, seed 0"
  world "$out/start_world" - -- --scenes 160 --frames 18 --keyframe-every 6 --radius 6 \
    --test-fraction 0 --seed 0
  end
  begin "the sparse-label world: 128 rooms x 61 frames, a labelled keyframe every 30, seed 2; tracking"
  world "$out/synth" "$out/track" --radius 15 -- "${sparse_world[@]}" --preview
  end
  begin "the starting network (configs/study/start.yaml): MVCNet-Mono on the start world"
  train configs/study/start.yaml "$out/start"
  fuse_and_eval "$out/start" "$out/track" "starting network"
  fixed_left=$((fixed_left - 1))
  end
  for seed in "${seeds[@]}"; do
    for v in "${variants[@]}"; do
      begin "${method[$v]}, seed $seed: fine-tuning to convergence, fusing, evaluating"
      tune "configs/study/$v.yaml" "$out/$v/seed$seed" "${method[$v]}" --set "train.seed=$seed"
      end
    done
  done
  for a in "${ablations[@]}"; do
    read -r name v settings <<<"$a"
    sets=()
    for s in $settings; do sets+=(--set "$s"); done
    begin "ablation $name: ${method[$v]}, seed 0, $settings"
    tune "configs/study/$v.yaml" "$out/ablations/$name/$v" "${method[$v]} ($name)" \
      --set train.seed=0 "${sets[@]}"
    end
  done
  if [ "${#dense_variants[@]}" -gt 0 ]; then
    begin "the dense-label world: the same rooms and images, labels on every frame, a keyframe every 6; tracking"
    world "$out/dense_synth" "$out/dense_track" --keyframe-every 6 --radius 6 -- "${dense_world[@]}"
    end
  fi
  for v in "${dense_variants[@]}"; do
    begin "dense labels: ${method[$v]}, seed 0 (trained on the dense world, scored on the same test keyframes)"
    tune "configs/study/$v.yaml" "$out/dense_labels/$v" "${method[$v]} (dense labels)" \
      --set train.seed=0 --set "data.train=[$out/dense_track]" --set "data.val=[$out/dense_track]"
    end
  done
fi

begin "results"
# The manifest: every run finished so far (with its training summary and evaluation).
entries=()
add() {  # model seed group ablation world run
  local run=$6
  [ -f "$run/summary.json" ] && [ -f "$run/fused.eval/report.json" ] &&
    [ -f "$run/fused.eval/confusions.json" ] || return 0
  entries+=("$(printf '{"model": "%s", "seed": %d, "group": "%s", "ablation": "%s", "world": "%s", "train_summary": "%s", "report": "%s", "confusions": "%s"}' \
    "$1" "$2" "$3" "${4//\"/\\\"}" "$5" "${run#"$out"/}/summary.json" "${run#"$out"/}/fused.eval/report.json" \
    "${run#"$out"/}/fused.eval/confusions.json")")
}
add "starting network" 0 start "" sparse "$out/start"
for seed in 0 1 2; do
  for v in "${variants[@]}"; do add "${method[$v]}" "$seed" main "" sparse "$out/$v/seed$seed"; done
done
for a in "${all_ablations[@]}"; do
  read -r name v settings <<<"$a"
  add "${method[$v]}" 0 ablation "$settings" sparse "$out/ablations/$name/$v"
done
for v in fusenet_sf3 mvcnet_maxpool; do
  add "${method[$v]}" 0 ablation "dense labels (a keyframe every 6 frames)" dense "$out/dense_labels/$v"
done
[ "${#entries[@]}" -gt 0 ] || { echo "no finished runs in $out yet" >&2; exit 1; }
{
  echo '{"protocol": "v2", "world": "sparse", "runs": ['
  for i in "${!entries[@]}"; do
    [ "$i" -gt 0 ] && echo ","
    printf '  %s' "${entries[$i]}"
  done
  echo
  echo ']}'
} >"$out/manifest.json.tmp"
mv "$out/manifest.json.tmp" "$out/manifest.json"
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
python3 scripts/study_report.py --manifest "$out/manifest.json" --out "$out" --commit "$commit" \
  --date "$(date -u +%F)"
# The chart: the main comparison, one bar group per model (mean over its seeds).
chart_reports=()
for run in "$out/start" "${variants[@]/#/$out/}"; do
  for r in "$run"/seed*/fused.eval/report.json "$run/fused.eval/report.json"; do
    [ -f "$r" ] && chart_reports+=("$r")
  done
done
"$bin/mvcnet-eval" --compare "${chart_reports[@]}" --out "$out/chart" >/dev/null
cp "$out/chart/comparison.png" "$out/results.png"
worked=1
end
cat "$out/results.md"
echo
echo "Files: $out/results.json, $out/claims.json, $out/results.md, $out/results.png. Total: $(( $(date +%s) - start )) s."
