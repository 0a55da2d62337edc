"""The peer of mvcnet_bench_fuse in plain PyTorch: one keyframe fused from 50 views at
320x240 as mvcnet-fuse does it (the keyframe alone, then the views in batches of 8; each
batch's class scores warped into the keyframe with its depth and poses, F.grid_sample,
occlusion test, summed), with the FuseNet-SF3 of fusenet_pytorch.py in eval mode.
Modes: "eager" (a PyTorch user's default: nn.Module, contiguous), "frozen"
(torch.jit.trace + torch.jit.freeze, channels_last model and inputs: the best settings
measured for this network, docs/benchmarks.md) and "onednn" (torch.jit.optimize_for_inference of the
frozen NCHW trace: oneDNN blocked layouts, the alternative measured and not taken). The
allocator is whatever the environment sets.
Prints one JSON line. Usage: fusion_pytorch.py WIDTH MODE THREADS [KEYFRAMES]"""
import json
import os
import resource
import sys
import time

import torch
import torch.nn.functional as F

from fusenet_pytorch import FuseNet

H, W, VIEWS, BATCH, CLASSES, OCCLUSION_TOL = 240, 320, 50, 8, 13, 0.05


class Finest(torch.nn.Module):
    def __init__(self, width):
        super().__init__()
        self.net = FuseNet(classes=CLASSES, width=width)

    def forward(self, rgb, depth):
        return self.net(rgb, depth)[-1]


def warp_into_key(scores, key_depth, depth, T_frame_key, K):
    """Scores of the frames [N,K,H,W] sampled at the keyframe pixels' projections."""
    n = scores.shape[0]
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32),
                          torch.arange(W, dtype=torch.float32), indexing="ij")
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    z = key_depth[0, 0]
    p = torch.stack([(u - cx) / fx * z, (v - cy) / fy * z, z, torch.ones_like(z)]).view(4, -1)
    q = (T_frame_key @ p)  # [N,4,HW]
    zq = q[:, 2]
    uq, vq = fx * q[:, 0] / zq + cx, fy * q[:, 1] / zq + cy
    grid = torch.stack([2 * uq / (W - 1) - 1, 2 * vq / (H - 1) - 1], -1).view(n, H, W, 2)
    sampled_depth = F.grid_sample(depth, grid, mode="nearest", align_corners=True).view(n, -1)
    valid = (z.view(1, -1) > 0) & (zq > 0) & ((sampled_depth - zq).abs() < OCCLUSION_TOL * zq)
    warped = F.grid_sample(scores, grid, mode="bilinear", align_corners=True)
    return (warped * valid.view(n, 1, H, W)).sum(0, keepdim=True)


def main(width, mode, threads, keyframes=1):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = Finest(width).eval()
    fmt = torch.channels_last if mode == "frozen" else torch.contiguous_format
    rgb = torch.rand(VIEWS + 1, 3, H, W)
    depth = 2.0 + 0.5 * torch.rand(VIEWS + 1, 1, H, W)
    T = torch.eye(4).repeat(VIEWS + 1, 1, 1)
    T[:, 0, 3] = torch.linspace(0, 0.1, VIEWS + 1)
    K = torch.tensor([[0.8 * W, 0, (W - 1) / 2], [0, 0.8 * W, (H - 1) / 2], [0, 0, 1.0]])
    with torch.no_grad():
        if mode == "frozen":
            model = model.to(memory_format=fmt)
            example = (rgb[:BATCH].contiguous(memory_format=fmt),
                       depth[:BATCH].contiguous(memory_format=fmt))
            model = torch.jit.freeze(torch.jit.trace(model, example))
        elif mode == "onednn":
            example = (rgb[:BATCH], depth[:BATCH])
            model = torch.jit.optimize_for_inference(torch.jit.freeze(torch.jit.trace(model, example)))
        elif mode != "eager":
            raise SystemExit("mode must be eager, frozen or onednn")

        def fuse_one():
            net = 0.0
            t = time.perf_counter()
            key = model(rgb[:1].contiguous(memory_format=fmt), depth[:1].contiguous(memory_format=fmt))
            net += time.perf_counter() - t
            fused = key.clone()
            for b in range(1, VIEWS + 1, BATCH):
                e = min(VIEWS + 1, b + BATCH)
                t = time.perf_counter()
                s = model(rgb[b:e].contiguous(memory_format=fmt),
                          depth[b:e].contiguous(memory_format=fmt))
                net += time.perf_counter() - t
                fused += warp_into_key(s, depth[:1], depth[b:e], T[b:e], K)
            return fused, net

        fuse_one()  # warm-up (a frozen graph's first calls are profiled and optimised)
        x = rgb[1:1 + BATCH].contiguous(memory_format=fmt)
        d = depth[1:1 + BATCH].contiguous(memory_format=fmt)
        model(x, d)
        t = time.perf_counter()
        for _ in range(3):
            model(x, d)
        network_per_view = (time.perf_counter() - t) / (3 * BATCH)
        t0 = time.perf_counter()
        network = 0.0
        for _ in range(keyframes):
            _, net = fuse_one()
            network += net
        seconds = time.perf_counter() - t0
    u = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({"case": "pytorch-fusion", "mode": mode,
                      "alloc": "reuse" if os.environ.get("MALLOC_MMAP_THRESHOLD_") else "default",
                      "width": width, "threads": threads,
                      "keyframes": keyframes, "views": VIEWS,
                      "keyframes_per_s": round(keyframes / seconds, 4),
                      "network_s": round(network, 2), "seconds": round(seconds, 2),
                      "system_s_total": round(u.ru_stime, 2),
                      "network_s_per_view": round(network_per_view, 4)}))


if __name__ == "__main__":
    main(float(sys.argv[1]), sys.argv[2], int(sys.argv[3]),
         int(sys.argv[4]) if len(sys.argv) > 4 else 1)
