"""The same single-view training step written in plain PyTorch: FuseNet-SF3 with
BatchNorm, in-place ReLU, ceil-mode pooling with indices, max-unpooling, dropout,
1x1 heads at five scales and deep supervision (nearest-subsampled labels stand in
for stochastic pooling; the cost is the same). The peer of mvcnet_bench_train's
"mono" case for time and peak memory. Prints one JSON line. FORMAT: contiguous (a PyTorch
user's default) or channels_last (model and inputs; the allocator is the environment's).
Usage: fusenet_pytorch.py WIDTH HEIGHT IMAGE_WIDTH STEPS THREADS [FORMAT]"""
import json
import os
import resource
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

ENC = [(64, 2), (128, 2), (256, 3), (512, 3), (512, 3)]
DEC = [[512, 512, 512], [512, 512, 256], [256, 256, 128], [128, 64], [64]]


def stack(cin, outs, drop=0.0):
    layers = []
    for i, c in enumerate(outs):
        layers += [nn.Conv2d(cin, c, 3, padding=1), nn.BatchNorm2d(c), nn.ReLU(inplace=True)]
        if i == 0 and drop > 0:
            layers.append(nn.Dropout(drop))
        cin = c
    return nn.Sequential(*layers)


class FuseNet(nn.Module):
    def __init__(self, classes=13, width=1.0, fused=3):
        super().__init__()
        ch = lambda c: max(1, round(c * width))
        self.fused = fused
        self.rgb, self.depth = nn.ModuleList(), nn.ModuleList()
        cin, din = 3, 1
        for b, (c, n) in enumerate(ENC):
            self.rgb.append(stack(cin, [ch(c)] * n))
            cin = ch(c)
            if b < fused:
                self.depth.append(stack(din, [ch(c)] * n))
                din = ch(c)
        self.dec, self.heads = nn.ModuleList(), nn.ModuleList()
        for b, outs in enumerate(DEC):
            self.dec.append(stack(cin, [ch(c) for c in outs], 0.5 if b < 3 else 0.0))
            cin = ch(outs[-1])
            self.heads.append(nn.Conv2d(cin, classes, 1))
        self.drop = nn.Dropout(0.5)

    def forward(self, x, d):
        idx, sizes = [], []
        for b in range(5):
            x = self.rgb[b](x)
            if b < self.fused:
                d = self.depth[b](d)
                x = x + d
            sizes.append(x.shape[2:])
            x, i = F.max_pool2d(x, 2, 2, ceil_mode=True, return_indices=True)
            idx.append(i)
            if b + 1 < self.fused:
                d = F.max_pool2d(d, 2, 2, ceil_mode=True)
            if b >= 2:
                x = self.drop(x)
        scores = []
        for s in range(5):
            b = 4 - s
            x = F.max_unpool2d(x, idx[b], 2, 2, output_size=sizes[b])
            x = self.dec[s](x)
            scores.append(self.heads[s](x))
        return scores


def rss_mib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def main(width, H, W, steps, threads, fmt="contiguous"):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    layout = {"contiguous": torch.contiguous_format, "channels_last": torch.channels_last}[fmt]
    net = FuseNet(width=width).train().to(memory_format=layout)
    opt = torch.optim.SGD(net.parameters(), lr=1e-3, momentum=0.9, weight_decay=5e-4)
    rgb = torch.rand(6, 3, H, W).contiguous(memory_format=layout)
    depth = torch.rand(6, 1, H, W).contiguous(memory_format=layout)
    labels = torch.randint(0, 14, (6, H, W))

    def step():
        opt.zero_grad()
        loss = 0
        for s, sc in enumerate(net(rgb, depth)):
            f = 2 ** (4 - s)
            lab = labels[:, ::f, ::f][:, : sc.shape[2], : sc.shape[3]]
            loss = loss + F.cross_entropy(sc, lab - 1, ignore_index=-1)
        loss.backward()
        opt.step()

    before = rss_mib()
    step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    per_step = (time.perf_counter() - t0) / steps
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"case": "pytorch-fusenet", "memory_format": fmt,
                      "alloc": "reuse" if os.environ.get("MALLOC_MMAP_THRESHOLD_") else "default",
                      "width": width, "height": H, "image_width": W,
                      "images": 6, "threads": threads, "step_s": round(per_step, 3),
                      "images_per_s": round(6 / per_step, 3), "s_per_image": round(per_step / 6, 3),
                      "peak_rss_mib": round(peak), "peak_above_model_mib": round(peak - before)}))


if __name__ == "__main__":
    main(float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]),
         *sys.argv[6:7])
