"""Calls every op from Python, checks it against stock PyTorch and backpropagates.
Run by ctest two ways: `test_ops.py LIBRARY` loads the build's libmvcnet_ops.so with
torch.ops.load_library and calls torch.ops.mvcnet.*; `test_ops.py --package SITE` imports
the mvcnet_ops package installed into SITE (tests/python/test_ops_package.py installs
it) and calls its typed wrappers, also from TorchScript."""
import os
import sys

import torch
import torch.nn.functional as F


def intrinsics(batch, fx, fy, cx, cy):
    K = torch.tensor([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    return K.expand(batch, 3, 3).contiguous()


def check(ops):
    torch.manual_seed(0)
    B, H, W = 2, 12, 16

    # depth_warp_grid: identity pose -> pixel centres, a pure x translation -> fx t / Z.
    depth = torch.full((B, 1, H, W), 2.0)
    K = intrinsics(B, 20.0, 20.0, 7.5, 5.5)
    T = torch.eye(4).expand(B, 4, 4).clone()
    T[:, 0, 3] = 0.2  # shift = 20 * 0.2 / 2 = 2 px
    grid, valid = ops.depth_warp_grid(depth, T, K, K, H, W)
    assert grid.shape == (B, H, W, 2) and valid.dtype == torch.bool
    assert valid[:, :, : W - 2].all() and not valid[:, :, W - 2 :].any()
    xs = torch.arange(W - 2, dtype=torch.float32) + 2
    assert torch.allclose(grid[0, 3, : W - 2, 0], xs * 2 / (W - 1) - 1, atol=1e-6)

    # warp_bilinear == grid_sample on valid pixels; gradients flow to src and grid.
    src = torch.randn(B, 5, H, W, requires_grad=True)
    g = grid.clone().requires_grad_(True)
    out = ops.warp_bilinear(src, g, valid)
    ref = F.grid_sample(src, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    ref = ref * valid.unsqueeze(1)
    assert torch.allclose(out, ref, atol=1e-5), (out - ref).abs().max()
    out.square().sum().backward()
    assert src.grad is not None and src.grad.abs().sum() > 0
    assert g.grad is not None and torch.isfinite(g.grad).all()
    assert torch.autograd.gradcheck(
        lambda s: ops.warp_bilinear(s, grid.double(), valid),
        (torch.randn(B, 2, H, W, dtype=torch.float64, requires_grad=True),),
    )

    # pool_grid: 2x2 means where all four fine cells are valid.
    cg, cv = ops.pool_grid(grid, valid, 2)
    assert cg.shape == (B, H // 2, W // 2, 2) and cv.shape == (B, H // 2, W // 2)
    assert torch.allclose(cg[0, 0, 0], grid[0, :2, :2].reshape(-1, 2).mean(0))

    # view_max_pool against a masked max; gradient reaches only the winning view.
    feats = torch.randn(3, B, 4, H, W, requires_grad=True)
    fvalid = torch.rand(3, B, H, W) > 0.3
    pooled, index = ops.view_max_pool(feats, fvalid)
    masked = feats.detach().masked_fill(~fvalid.unsqueeze(2), float("-inf"))
    values, ref_index = masked.max(0)
    any_valid = fvalid.any(0).unsqueeze(1).expand_as(values)
    assert torch.equal(pooled.detach(), torch.where(any_valid, values, torch.zeros(())))
    assert torch.equal(index, torch.where(any_valid, ref_index, torch.full((), -1)))
    pooled.sum().backward()
    assert feats.grad.sum().item() == (index >= 0).sum().item()
    assert torch.autograd.gradcheck(
        lambda f: ops.view_max_pool(f, fvalid[:, :1, :4, :4])[0],
        (torch.randn(3, 1, 2, 4, 4, dtype=torch.float64, requires_grad=True),),
    )

    # stochastic_label_pool: seeded, ceil sizes, labels drawn from their block.
    labels = torch.randint(1, 14, (B, H + 1, W + 3))
    a = ops.stochastic_label_pool(labels, 4, 0, 3)
    assert a.shape == (B, 4, 5) and torch.equal(a, ops.stochastic_label_pool(labels, 4, 0, 3))

    # Double backward (create_graph=True): gradgradcheck where it is implemented, an
    # error naming the op where it is not (through warp_bilinear's grid).
    gd, vd = grid[:1, :3, :4].double(), valid[:1, :3, :4]
    assert torch.autograd.gradgradcheck(
        lambda s: ops.warp_bilinear(s, gd, vd),
        (torch.randn(1, 2, 4, 5, dtype=torch.float64, requires_grad=True),),
    )
    assert torch.autograd.gradgradcheck(
        lambda g: ops.pool_grid(g, fvalid[0, :1, :5, :5], 2)[0],
        (torch.rand(1, 5, 5, 2, dtype=torch.float64, requires_grad=True),),
    )
    assert torch.autograd.gradgradcheck(
        lambda f: ops.view_max_pool(f, fvalid[:, :1, :3, :3])[0],
        (torch.randn(3, 1, 2, 3, 3, dtype=torch.float64, requires_grad=True),),
    )
    s2 = torch.randn(1, 2, 4, 5, dtype=torch.float64, requires_grad=True)
    g2 = gd.clone().requires_grad_(True)
    gs, gg = torch.autograd.grad(ops.warp_bilinear(s2, g2, vd).square().sum(), (s2, g2),
                                 create_graph=True)
    try:
        (gs.square().sum() + gg.square().sum()).backward()
    except RuntimeError as e:
        assert "mvcnet::warp_bilinear: double backward" in str(e), str(e)
    else:
        raise AssertionError("double backward through the grid was accepted")

    # Errors surface as RuntimeError naming the argument.
    try:
        ops.warp_bilinear(src, grid.double(), valid)
    except RuntimeError as e:
        assert "'grid'" in str(e), str(e)
    else:
        raise AssertionError("dtype mismatch was accepted")


def check_package(site):
    import mvcnet_ops

    where = os.path.realpath(mvcnet_ops.__file__)
    assert where.startswith(os.path.realpath(site) + os.sep), f"imported {where}, not from {site}"
    assert os.path.realpath(mvcnet_ops.library_path()).startswith(os.path.realpath(site))
    check(mvcnet_ops)
    for name in mvcnet_ops.__all__:
        assert getattr(mvcnet_ops, name).__doc__, f"mvcnet_ops.{name} has no docstring"
    if torch.version.cuda is None:  # a CPU-only torch: no CUDA kernels can be in
        assert not mvcnet_ops.has_cuda_kernels()

    # The typed wrappers compile into TorchScript and give the eager results.
    @torch.jit.script
    def warp_and_pool(src: torch.Tensor, grid: torch.Tensor, valid: torch.Tensor):
        warped = mvcnet_ops.warp_bilinear(src, grid, valid)
        coarse, coarse_valid = mvcnet_ops.pool_grid(grid, valid, 2)
        pooled, index = mvcnet_ops.view_max_pool(warped.unsqueeze(0), valid.unsqueeze(0))
        return pooled, coarse, coarse_valid

    B, H, W = 1, 6, 8
    src = torch.randn(B, 3, H, W)
    grid = torch.rand(B, H, W, 2) * 2 - 1
    valid = torch.rand(B, H, W) > 0.2
    got = warp_and_pool(src, grid, valid)
    warped = mvcnet_ops.warp_bilinear(src, grid, valid)
    want = (mvcnet_ops.view_max_pool(warped.unsqueeze(0), valid.unsqueeze(0))[0],
            *mvcnet_ops.pool_grid(grid, valid, 2))
    for a, b in zip(got, want):
        assert torch.equal(a, b)
    assert "mvcnet::warp_bilinear" in str(warp_and_pool.inlined_graph)


def main(argv):
    if argv[0] == "--package":
        check_package(argv[1])
    else:
        torch.ops.load_library(argv[0])
        check(torch.ops.mvcnet)
    print("python ops test: all checks passed")


if __name__ == "__main__":
    main(sys.argv[1:])
