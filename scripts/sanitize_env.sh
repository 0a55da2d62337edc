# Sourced by scripts/test.sh --sanitize and scripts/fuzz.sh: the one sanitized build
# (clang, -O1 -g, ASan + UBSan + libFuzzer coverage) both use, and the run-time options.
# BUILD_DIR overrides its folder (default: build-sanitize).
build="${BUILD_DIR:-build-sanitize}"

configure_sanitized_build() {
  local sanitizers="$1"
  command -v clang++ >/dev/null ||
    { echo "clang++ not found: bash scripts/setup.sh --checks installs clang" >&2; exit 1; }
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DMVCNET_SANITIZE="$sanitizers" -DMVCNET_FUZZ=ON -DMVCNET_BUILD_BENCH=OFF
}

# Reports name the source line; a finding fails the program. LibTorch's own allocations
# on its error paths are not ours: scripts/lsan_suppressions.txt names them.
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=0:halt_on_error=1:detect_odr_violation=0}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan_suppressions.txt:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
