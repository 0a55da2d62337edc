#!/usr/bin/env bash
# Configures, builds and runs the whole test suite (GoogleTest and the Python op test,
# all under ctest). BUILD_DIR overrides the build folder (default: build).
#
# --sanitize (or SANITIZE=address,undefined): the same suite built with clang, ASan and
# UBSan (and libFuzzer coverage, so scripts/fuzz.sh shares the build) in build-sanitize,
# plus each fuzz target replaying its seed corpus. docs/testing.md, "Sanitizers and fuzzing".
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize="${SANITIZE:-}"
for arg in "$@"; do
  case "$arg" in
    --sanitize) sanitize="${sanitize:-address,undefined}" ;;
    *) echo "scripts/test.sh: unknown argument '$arg' (known: --sanitize)" >&2; exit 2 ;;
  esac
done
if [[ -n "$sanitize" ]]; then
  source scripts/sanitize_env.sh
  configure_sanitized_build "$sanitize"
  cmake --build "$build"
  ctest --test-dir "$build" --output-on-failure
  exit
fi
build="${BUILD_DIR:-build}"
# The benchmarks are not tests: scripts/bench.sh builds them (about 1.5 of the 2-core
# machine's build minutes saved here).
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMVCNET_BUILD_BENCH=OFF
cmake --build "$build"
ctest --test-dir "$build" --output-on-failure
