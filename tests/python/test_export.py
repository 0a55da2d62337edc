"""Loads models exported from C++ (mvcnet_export_fixture) with torch.jit.load after
torch.ops.load_library, and checks forward and fuse against the C++ modules' outputs.
Arguments: the ops library, the fixture's folder. With MVCNET_OPS_COMPOSITE=1 the ops run
their composite implementation (the one every non-CPU device runs) and the models are
moved with .to() first, as a user moves them to a GPU. Both exports: the frozen one
(model*.pt, BatchNorm folded: equal within float rounding, no parameters left) and the
plain one (plain*.pt: parameters, trainable)."""
import os
import sys

import torch


def main(library, folder):
    torch.ops.load_library(library)
    composite = os.environ.get("MVCNET_OPS_COMPOSITE") == "1"
    expected = torch.jit.load(os.path.join(folder, "expected.pt"))
    rgb, depth, T, K = expected.rgb, expected.depth, expected.T, expected.K
    for classes, form in ((13, "model"), (40, "model"), (13, "plain"), (40, "plain")):
        model = torch.jit.load(os.path.join(folder, f"{form}{classes}.pt"))
        assert (len(list(model.parameters())) == 0) == (form == "model"), form
        if composite:
            model = model.to(torch.device("cpu"), torch.float32)
        assert model.num_classes == classes and len(model.class_names) == classes
        assert (model.height, model.width) == tuple(rgb.shape[2:])
        with torch.no_grad():
            scores = model(rgb, depth)
            fused = model.fuse(rgb, depth, T, K)
        want = getattr(expected, f"forward{classes}")
        assert torch.allclose(scores, want, atol=1e-5, rtol=1e-5), (scores - want).abs().max()
        want = getattr(expected, f"fuse{classes}")
        assert fused.shape == (1, classes) + tuple(rgb.shape[2:])
        assert torch.allclose(fused, want, atol=1e-4, rtol=1e-5), (fused - want).abs().max()
    print("python export test (%s ops): forward and fuse of the frozen and the plain export "
          "match the C++ modules for 13 and 40 classes" % ("composite" if composite else "CPU kernel"))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
