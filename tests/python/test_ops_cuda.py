"""The CUDA kernels against the composite path and the CPU kernels (scripts/gpu_check.sh;
needs a GPU and the mvcnet_ops package built with CUDA).

    test_ops_cuda.py run OUT.pt     # every op and gradient on CUDA, saved
    test_ops_cuda.py check A.pt B.pt  # A (the kernels) against B (MVCNET_OPS_COMPOSITE=1)

`run` also checks each op on CUDA against the same op on the CPU kernels, float64
gradchecks on CUDA, and the counter-based labels (the same for a seed on both devices).
"""
import sys

import torch

import mvcnet_ops as ops


def scene(gen, B=2, H=24, W=32, dtype=torch.float32, device="cuda"):
    depth = (1.0 + 2.0 * torch.rand(B, 1, H, W, generator=gen, dtype=torch.float64))
    depth[torch.rand(B, 1, H, W, generator=gen) < 0.05] = 0
    K = torch.tensor([[0.9 * W, 0, (W - 1) / 2], [0, 0.9 * W, (H - 1) / 2], [0, 0, 1.0]],
                     dtype=torch.float64).expand(B, 3, 3).contiguous()
    T = torch.eye(4, dtype=torch.float64).expand(B, 4, 4).clone()
    T[:, 0, 3] = 0.05
    T[:, 1, 3] = -0.03
    return [t.to(device=device, dtype=dtype) for t in (depth, T, K)]


def outputs(device, dtype):
    gen = torch.Generator().manual_seed(5)
    depth, T, K = scene(gen, dtype=dtype, device=device)
    B, _, H, W = depth.shape
    out = {}
    grid, valid = ops.depth_warp_grid(depth, T, K, K, H, W, depth, 0.05)
    out["grid"], out["valid"] = grid, valid
    src = torch.randn(B, 7, H, W, generator=gen, dtype=torch.float64).to(device, dtype)
    g = (torch.rand(B, H, W, 2, generator=gen, dtype=torch.float64) * 2.4 - 1.2).to(device, dtype)
    s = src.clone().requires_grad_(True)
    gg = g.clone().requires_grad_(True)
    w = ops.warp_bilinear(s, gg, valid)
    grads = torch.autograd.grad(w.square().sum(), (s, gg))
    out["warp"], out["warp_dsrc"], out["warp_dgrid"] = w.detach(), grads[0], grads[1]
    gp = g.clone().requires_grad_(True)
    coarse, coarse_valid = ops.pool_grid(gp, valid, 3)
    out["pool"], out["pool_valid"] = coarse.detach(), coarse_valid
    out["pool_dgrid"] = torch.autograd.grad(coarse.sum(), gp)[0]
    feats = (torch.randint(0, 4, (4, B, 3, H, W), generator=gen) - 1.0).to(device, dtype)
    fvalid = (torch.rand(4, B, H, W, generator=gen) > 0.3).to(device)
    f = feats.clone().requires_grad_(True)
    pooled, index = ops.view_max_pool(f, fvalid)
    out["max"], out["max_index"] = pooled.detach(), index
    out["max_dfeats"] = torch.autograd.grad(pooled.sum(), f)[0]
    labels = torch.randint(0, 14, (B, H, W), generator=gen).to(device)
    out["labels"] = ops.stochastic_label_pool(labels, 4, 0, 17)
    return {k: v.cpu() for k, v in out.items()}


def compare(a, b, what, tol):
    for k in a:
        x, y = a[k], b[k]
        assert x.shape == y.shape, (what, k, x.shape, y.shape)
        if x.is_floating_point():
            assert torch.allclose(x, y, rtol=tol, atol=tol, equal_nan=True), (
                what, k, (x - y).abs().nan_to_num(0).max().item())
        else:
            assert torch.equal(x, y), (what, k)


def run(path):
    assert torch.cuda.is_available(), "no CUDA device"
    result = {}
    for dtype, tol in ((torch.float32, 1e-4), (torch.float64, 1e-10)):
        cuda, cpu = outputs("cuda", dtype), outputs("cpu", dtype)
        compare(cuda, cpu, f"CUDA against the CPU kernels ({dtype})", tol)
        result[str(dtype)] = cuda
    # float64 gradchecks on CUDA.
    gen = torch.Generator().manual_seed(3)
    depth, T, K = scene(gen, B=1, H=6, W=7, dtype=torch.float64)
    grid, valid = ops.depth_warp_grid(depth, T, K, K, 6, 7)
    assert torch.autograd.gradcheck(
        lambda s, g: ops.warp_bilinear(s, g, valid),
        (torch.randn(1, 2, 6, 7, dtype=torch.float64, device="cuda", requires_grad=True),
         (grid * 0.9).detach().requires_grad_(True)))
    assert torch.autograd.gradcheck(
        lambda g: ops.pool_grid(g, valid, 2)[0],
        (torch.rand(1, 6, 7, 2, dtype=torch.float64, device="cuda", requires_grad=True),))
    fvalid = torch.rand(3, 1, 6, 7, device="cuda") > 0.3
    assert torch.autograd.gradcheck(
        lambda f: ops.view_max_pool(f, fvalid)[0],
        (torch.randn(3, 1, 2, 6, 7, dtype=torch.float64, device="cuda", requires_grad=True),))
    torch.save(result, path)
    print("CUDA kernels: every op and gradient agrees with the CPU kernels; gradchecks pass")


def check(a_path, b_path):
    a, b = torch.load(a_path), torch.load(b_path)
    for dtype, tol in (("torch.float32", 1e-4), ("torch.float64", 1e-10)):
        compare(a[dtype], b[dtype], f"CUDA kernels against the composite path ({dtype})", tol)
    print("CUDA kernels agree with the composite path on CUDA")


if __name__ == "__main__":
    {"run": lambda: run(sys.argv[2]), "check": lambda: check(sys.argv[2], sys.argv[3])}[sys.argv[1]]()
