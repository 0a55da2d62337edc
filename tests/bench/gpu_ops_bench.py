"""Each op forward + backward on a GPU at the paper's feature size (6 views x 64 channels
x 240 x 320), beside stock PyTorch doing the same work (scripts/gpu_check.sh runs it
twice: with the CUDA kernels, and with MVCNET_OPS_COMPOSITE=1 for the composite path).

    gpu_ops_bench.py OUT.json [reps]
"""
import json
import sys

import torch
import torch.nn.functional as F

import mvcnet_ops as ops


def timed(fn, reps):
    for _ in range(3):
        fn()
    torch.cuda.synchronize()
    times = []
    for _ in range(reps):
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        fn()
        end.record()
        torch.cuda.synchronize()
        times.append(start.elapsed_time(end))
    times.sort()
    return times[len(times) // 2]


def main(out, reps=20):
    dev = "cuda"
    V, C, H, W = 6, 64, 240, 320
    torch.manual_seed(0)
    depth = 1 + 2 * torch.rand(V, 1, H, W, device=dev)
    K = torch.tensor([[0.9 * W, 0, (W - 1) / 2], [0, 0.9 * W, (H - 1) / 2], [0, 0, 1.0]],
                     device=dev).expand(V, 3, 3).contiguous()
    T = torch.eye(4, device=dev).expand(V, 4, 4).clone()
    T[:, 0, 3] = 0.05
    grid, valid = ops.depth_warp_grid(depth, T, K, K, H, W)
    src = torch.randn(V, C, H, W, device=dev, requires_grad=True)
    g = grid.clone().requires_grad_(True)
    feats = torch.randn(V, 1, C, H, W, device=dev, requires_grad=True)
    fvalid = valid.unsqueeze(1)
    labels = torch.randint(0, 14, (V, H, W), device=dev)

    def warp_ours():
        ops.warp_bilinear(src, g, valid).sum().backward()

    def warp_stock():
        out = F.grid_sample(src, g, mode="bilinear", padding_mode="zeros", align_corners=True)
        (out * valid.unsqueeze(1)).sum().backward()

    def max_ours():
        ops.view_max_pool(feats, fvalid)[0].sum().backward()

    def max_stock():
        masked = feats.masked_fill(~fvalid.unsqueeze(2), float("-inf"))
        torch.amax(masked, 0).nan_to_num(0, 0, 0).sum().backward()

    def pool_ours():
        ops.pool_grid(g, valid, 2)[0].sum().backward()

    def pool_stock():
        F.avg_pool2d(g.permute(0, 3, 1, 2), 2, ceil_mode=True).sum().backward()

    rows = {
        "depth_warp_grid": {"ours_ms": timed(lambda: ops.depth_warp_grid(depth, T, K, K, H, W, depth), reps)},
        "warp_bilinear": {"ours_ms": timed(warp_ours, reps), "stock_ms": timed(warp_stock, reps),
                          "stock": "grid_sample + mask"},
        "pool_grid": {"ours_ms": timed(pool_ours, reps), "stock_ms": timed(pool_stock, reps),
                      "stock": "avg_pool2d"},
        "view_max_pool": {"ours_ms": timed(max_ours, reps), "stock_ms": timed(max_stock, reps),
                          "stock": "masked_fill + amax"},
        "stochastic_label_pool": {"ours_ms": timed(lambda: ops.stochastic_label_pool(labels, 2, 0, 1), reps)},
    }
    info = {"device": torch.cuda.get_device_name(), "torch": torch.__version__,
            "cuda": torch.version.cuda, "cuda_kernels": ops.has_cuda_kernels(),
            "size": [V, C, H, W], "reps": reps, "ops": rows}
    with open(out, "w") as f:
        json.dump(info, f, indent=2)
    print(json.dumps(info, indent=2))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20)
