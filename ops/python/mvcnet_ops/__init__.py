"""MVCNet's custom ops for PyTorch (Ma, Stueckler, Kerl and Cremers, IROS 2017).

``import mvcnet_ops`` loads the compiled library shipped in the package, which registers
``torch.ops.mvcnet.*`` for Python and TorchScript alike. The functions below are typed
wrappers with the conventions written out; each call goes through the dispatcher, so
autograd, ``torch.jit.script`` and every device work the same:

- CPU tensors run the hand-written CPU kernels;
- CUDA tensors run the CUDA kernels where the package was built with them
  (``mvcnet_ops.has_cuda_kernels()``), otherwise the composite path;
- every other device (and CUDA without the kernels) runs the composite path: the same
  computation written in stock ATen operations.

Conventions: images ``[B, C, H, W]``; depth in metres, 0 or NaN = missing; poses
``T_a_b`` (4x4) map camera-b points into camera a; intrinsics ``K`` (3x3) with last row
``[0, 0, 1]``; sampling grids ``[B, H, W, 2]`` of (x, y) normalised as
``grid_sample(..., align_corners=True)`` reads them (-1 = the centre of the first pixel,
+1 = the centre of the last), -2 where a pixel is invalid.
"""
import os as _os
from typing import Optional, Tuple

import torch

__version__ = "0.9.0"
__all__ = [
    "depth_warp_grid",
    "warp_bilinear",
    "pool_grid",
    "view_max_pool",
    "stochastic_label_pool",
    "library_path",
    "has_cuda_kernels",
]

_here = _os.path.dirname(_os.path.abspath(__file__))


def library_path() -> str:
    """The path of the compiled op library this package loaded."""
    return _os.path.join(_here, "lib", "libmvcnet_ops.so")


def _load() -> None:
    path = library_path()
    if not _os.path.isfile(path):
        raise ImportError(
            f"mvcnet_ops: {path} is missing: the package was not built "
            "(install it with `python3 -m pip install --no-build-isolation ./ops`)"
        )
    try:
        torch.ops.load_library(path)
    except OSError as e:
        raise ImportError(
            f"mvcnet_ops: {path} does not load into this torch {torch.__version__} ({e}); "
            "the package must be built against the torch that imports it: reinstall it "
            "with --no-build-isolation"
        ) from e


_load()


def has_cuda_kernels() -> bool:
    """Whether the CUDA kernels were compiled in (else CUDA tensors take the composite path)."""
    return torch._C._dispatch_has_kernel_for_dispatch_key("mvcnet::warp_bilinear", "CUDA")


def depth_warp_grid(
    depth_key: torch.Tensor,
    T_src_key: torch.Tensor,
    K_key: torch.Tensor,
    K_src: torch.Tensor,
    src_height: int,
    src_width: int,
    depth_src: Optional[torch.Tensor] = None,
    occlusion_tol: float = 0.05,
) -> Tuple[torch.Tensor, torch.Tensor]:
    """Where each keyframe pixel lands in a source view (the paper's warping, eq. 2).

    For keyframe pixel x at depth Z_key(x): x_w = pi(K_src T_src_key pi^-1(x, Z_key(x))).

    Args:
        depth_key: ``[B, 1, H, W]`` keyframe depth, metres (0 or NaN: missing).
        T_src_key: ``[B, 4, 4]`` keyframe-to-source pose (last row ``[0, 0, 0, 1]``).
        K_key, K_src: ``[B, 3, 3]`` intrinsics of the keyframe and the source image.
        src_height, src_width: the source image's size.
        depth_src: optional ``[B, 1, src_height, src_width]`` source depth: a point whose
            source depth disagrees (by more than ``occlusion_tol`` times its depth) with
            every measured neighbour of where it lands is occluded.
        occlusion_tol: relative depth tolerance of the occlusion test.

    Returns:
        ``(grid, valid)``: ``grid [B, H, W, 2]`` normalised (x, y), -2 where invalid;
        ``valid [B, H, W]`` bool, false where the depth is missing, the point is behind
        the source camera, lands outside the source image, or is occluded.
        Not differentiable.
    """
    return torch.ops.mvcnet.depth_warp_grid(
        depth_key, T_src_key, K_key, K_src, src_height, src_width, depth_src, occlusion_tol
    )


def warp_bilinear(src: torch.Tensor, grid: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Bilinear sampling of ``src`` at ``grid``, zero where ``valid`` is false.

    Args:
        src: ``[B, C, Hs, Ws]`` floating point (contiguous or channels-last).
        grid: ``[B, H, W, 2]`` of the same dtype (``depth_warp_grid``'s).
        valid: ``[B, H, W]`` bool.

    Returns:
        ``[B, C, H, W]``: equal to ``grid_sample(src, grid, mode="bilinear",
        padding_mode="zeros", align_corners=True)`` on valid pixels, 0 elsewhere.
        Differentiable with respect to ``src`` and ``grid``.
    """
    return torch.ops.mvcnet.warp_bilinear(src, grid, valid)


def pool_grid(grid: torch.Tensor, valid: torch.Tensor, factor: int) -> Tuple[torch.Tensor, torch.Tensor]:
    """The grid of the next coarser scale (the paper's multi-scale warping).

    Each coarse cell is the mean of its ``factor x factor`` fine cells (ceil mode: border
    blocks average the cells that exist); a coarse cell is valid only if all its fine
    cells are (else -2 and false).

    Returns:
        ``(grid [B, ceil(H/f), ceil(W/f), 2], valid [B, ceil(H/f), ceil(W/f)])``.
        Differentiable with respect to ``grid``.
    """
    return torch.ops.mvcnet.pool_grid(grid, valid, factor)


def view_max_pool(feats: torch.Tensor, valid: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
    """Element-wise max over the valid views (MVCNet-MaxPool's pooling).

    Args:
        feats: ``[V, B, C, H, W]``, the views' features (warped into the keyframe).
        valid: ``[V, B, H, W]`` bool, where each view sees the keyframe pixel.

    Returns:
        ``(pooled [B, C, H, W], view_index [B, C, H, W] int64)``: the maximum over the
        valid views and the view it came from; 0 and -1 where no view is valid. Ties go
        to the lowest view index; the first NaN wins, as in ``torch.max``. The gradient
        goes to the winning view only.
    """
    return torch.ops.mvcnet.view_max_pool(feats, valid)


def stochastic_label_pool(
    labels: torch.Tensor, factor: int, void_label: int = 0, seed: int = -1
) -> torch.Tensor:
    """Labels of the next coarser scale for deep supervision.

    Each ``factor x factor`` block takes the label of a uniformly chosen non-void pixel
    of it (void only if the whole block is void).

    Args:
        labels: ``[B, H, W]`` int64.
        seed: ``>= 0``: the result depends on the seed only (not on the device or the
            thread count); -1 draws the seed from torch's default CPU generator
            (``torch.manual_seed``).

    Returns:
        ``[B, ceil(H/f), ceil(W/f)]`` int64.
    """
    return torch.ops.mvcnet.stochastic_label_pool(labels, factor, void_label, seed)
