#!/usr/bin/env bash
# Installs everything the build, the tests and the tools need, from Debian packages.
# Idempotent: packages already present are not touched, apt-get runs only when needed.
set -euo pipefail

packages=(
  build-essential cmake ninja-build clang-format
  libtorch-dev python3-torch python3-numpy
  libopencv-dev libopencv-contrib-dev libeigen3-dev libyaml-cpp-dev libspdlog-dev
  libcli11-dev libhdf5-dev libgloo-dev zlib1g-dev
  # the keyframe pose graph (Ceres); Open3D, the odometry benchmark's peer (and the 3D map's parts)
  libceres-dev libopen3d-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # the checking builds (scripts/test.sh --sanitize, scripts/fuzz.sh): clang, its
  # sanitizer and libFuzzer runtimes, llvm-symbolizer for readable reports
  clang libclang-rt-dev llvm
)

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
