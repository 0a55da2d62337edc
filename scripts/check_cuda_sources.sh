#!/usr/bin/env bash
# Parses and type-checks the CUDA kernels (ops/src/cuda/*.cu) with the host compiler on
# a machine without a CUDA toolkit: each kernel launch `k<<<...>>>(args)` becomes a call
# `k(args)`, and tests/cuda_shim/ stands in for the CUDA headers and keywords. It catches
# what a compiler catches (names, types, the shared math's signatures, registration); it
# proves nothing about the kernels on a GPU (scripts/gpu_check.sh does that).
# Usage: bash scripts/check_cuda_sources.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/cuda"
torch_inc=$(/usr/bin/python3 -c "import torch.utils.cpp_extension as c; print(' '.join('-isystem ' + p for p in c.include_paths()))" 2>/dev/null || true)
[[ -n "$torch_inc" ]] || torch_inc="-isystem /usr/include -isystem /usr/include/torch/csrc/api/include"
status=0
for f in ops/src/cuda/*.cu; do
  out="$tmp/cuda/$(basename "$f" .cu).cpp"
  # The launches as calls (the shim has no <<< >>>); #include paths resolve from the copy.
  sed -E 's/<<<[^>]*>>>//' "$f" | sed -E 's|#include "\.\./|#include "'"$PWD"'/ops/src/|; s|#include "launch.cuh"|#include "'"$PWD"'/ops/src/cuda/launch.cuh"|' >"$out"
  if g++ -std=c++17 -fsyntax-only -Wall -Wextra -Wno-unused-parameter -D_GLIBCXX_USE_CXX11_ABI=1 \
      -include tests/cuda_shim/cuda_shim.h -isystem tests/cuda_shim $torch_inc \
      -I ops/include -I ops/src "$out"; then
    echo "ok: $f"
  else
    echo "FAILED: $f" >&2
    status=1
  fi
done
exit $status
