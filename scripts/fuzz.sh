#!/usr/bin/env bash
# Runs every libFuzzer target (tests/fuzz) for SECONDS each (default 60), two at a time,
# on the sanitized build that scripts/test.sh --sanitize uses (built here if needed).
# Each target starts from its seed corpus (tests/fuzz/corpus/<name>, read only) and
# keeps what it learns in build-sanitize/fuzz/<name>/corpus; a crash or finding is
# written to build-sanitize/fuzz/<name>/ (crash-*, leak-*, timeout-*) and fails the
# script. Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (docs/testing.md, "Sanitizers and fuzzing")
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
source scripts/sanitize_env.sh
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  targets=(sequence config tum image nyu_raw checkpoint ops report map_files volume_file)
fi
configure_sanitized_build address,undefined >/dev/null
cmake --build "$build" --target "${targets[@]/%/_fuzz}"

# Uncaught C++ exceptions are findings (libFuzzer reports them as deadly signals); a
# leak check runs at the end of each run; 4 GiB RSS, 2048 MiB per allocation at most.
run_target() {
  local name="$1" out="$build/fuzz/$1"
  mkdir -p "$out/corpus"
  echo "fuzz: $name for ${seconds}s"
  (cd "$out" && "$OLDPWD/$build/bin/${name}_fuzz" -max_total_time="$seconds" -rss_limit_mb=4096 \
     -malloc_limit_mb=2048 -timeout=30 -print_final_stats=1 -artifact_prefix="$PWD/" \
     corpus "$OLDPWD/tests/fuzz/corpus/$name" >log.txt 2>&1) || {
    echo "fuzz: $name FAILED: see $out/log.txt"; tail -40 "$out/log.txt"; return 1; }
  grep -E "stat::number_of_executed_units|stat::new_units_added" "$out/log.txt" |
    sed "s/^/fuzz: $name /"
}

failed=0
pids=()
for name in "${targets[@]}"; do
  run_target "$name" &
  pids+=($!)
  if [[ ${#pids[@]} -ge 2 ]]; then
    wait "${pids[0]}" || failed=1
    pids=("${pids[@]:1}")
  fi
done
for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
exit $failed
