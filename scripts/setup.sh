#!/usr/bin/env bash
# Installs what the demo and the tests need, from Debian packages (--checks: also the
# sanitizer, fuzz, benchmark and format toolchain).
# Idempotent: packages already present are not touched, apt-get runs only when needed.
set -euo pipefail

# What the README's two commands need (the demo and the tests).
packages=(
  build-essential cmake ninja-build
  libtorch-dev python3-torch python3-numpy
  libopencv-dev libopencv-contrib-dev libeigen3-dev libyaml-cpp-dev libspdlog-dev
  libcli11-dev libhdf5-dev libgloo-dev zlib1g-dev
  # the keyframe pose graph (Ceres); Open3D (the 3D map's parts)
  libceres-dev libopen3d-dev
  libgtest-dev libgmock-dev
)
# --checks: the checking toolchain as well (docs/testing.md): clang, its sanitizer and
# libFuzzer runtimes and llvm-symbolizer (scripts/test.sh --sanitize, scripts/fuzz.sh),
# clang-format (the code style), ccache (faster rebuilds; used when installed, never
# required). The benchmarks (scripts/bench.sh) need nothing more than the build.
checks=(clang libclang-rt-dev llvm clang-format ccache)
for arg in "$@"; do
  case "$arg" in
    --checks) packages+=("${checks[@]}") ;;
    -h|--help) echo "usage: scripts/setup.sh [--checks]"; exit 0 ;;
    *) echo "scripts/setup.sh: unknown argument '$arg' (known: --checks)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages are installed"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
