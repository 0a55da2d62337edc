#!/usr/bin/env bash
# The GPU check of the ops (docs/python_ops.md, "On a GPU"): on a machine with an NVIDIA
# GPU, a CUDA PyTorch and nvcc, builds the mvcnet_ops package with its CUDA kernels
# against that PyTorch, checks every op and gradient on CUDA against the CPU kernels and
# the composite path (tests/python/test_ops_cuda.py), and times each op forward +
# backward at 6 x 64 x 240 x 320 with the kernels, with the composite path and beside
# stock PyTorch (tests/bench/gpu_ops_bench.py). Results: OUT (default build-gpu/).
# Usage: bash scripts/gpu_check.sh [OUT]   (PYTHON=... picks the interpreter)
# Not run yet: no GPU has been lent to this project (docs/python_ops.md).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-build-gpu}"
py="${PYTHON:-python3}"
mkdir -p "$out"
"$py" -c "import torch; assert torch.cuda.is_available(), 'no CUDA device visible to torch'; print(torch.__version__, torch.version.cuda, torch.cuda.get_device_name())"
site="$out/site"
rm -rf "$site"
MVCNET_OPS_CUDA=ON "$py" -m pip install --no-build-isolation --no-deps --target "$site" ./ops
export PYTHONPATH="$PWD/$site"
"$py" -c "import mvcnet_ops; assert mvcnet_ops.has_cuda_kernels(), 'built without the CUDA kernels'"
# The CPU-side package test as well (every op against stock PyTorch, TorchScript).
"$py" tests/python/test_ops.py --package "$site"
"$py" tests/python/test_ops_cuda.py run "$out/kernels.pt"
MVCNET_OPS_COMPOSITE=1 "$py" tests/python/test_ops_cuda.py run "$out/composite.pt"
"$py" tests/python/test_ops_cuda.py check "$out/kernels.pt" "$out/composite.pt"
"$py" tests/bench/gpu_ops_bench.py "$out/bench_kernels.json"
MVCNET_OPS_COMPOSITE=1 "$py" tests/bench/gpu_ops_bench.py "$out/bench_composite.json"
echo "gpu_check: done; timings in $out/bench_kernels.json and $out/bench_composite.json"
