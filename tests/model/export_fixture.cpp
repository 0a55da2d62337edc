// Writes exported models (13 and 40 classes) and, in a TorchScript container, the
// inputs and the C++ modules' outputs for them: the Python test loads both and checks
// that the exported models give the same answers there.
#include <torch/script.h>
#include <torch/torch.h>

#include <filesystem>
#include <iostream>

#include "model_fixtures.h"
#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet/model/torchscript_export.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: mvcnet_export_fixture OUT_DIR\n";
    return 2;
  }
  namespace fs = std::filesystem;
  using namespace mvcnet;
  const fs::path dir = argv[1];
  fs::create_directories(dir);
  const int64_t H = 32, W = 40, N = 3;
  torch::jit::Module expected("Expected");
  auto gen = at::detail::createCPUGenerator(8);
  auto rgb = torch::rand({N, 3, H, W}, gen);
  auto depth = test::smooth_depth(N, H, W);
  auto T = torch::eye(4).repeat({N, 1, 1});
  T[1][0][3] = 0.02;
  T[2][1][3] = -0.01;
  auto K = test::pinhole(H, W);
  expected.register_attribute("rgb", c10::TensorType::get(), rgb);
  expected.register_attribute("depth", c10::TensorType::get(), depth);
  expected.register_attribute("T", c10::TensorType::get(), T);
  expected.register_attribute("K", c10::TensorType::get(), K);
  for (int64_t classes : {13, 40}) {
    torch::manual_seed(classes);
    model::ModelInfo info;
    info.options = test::tiny_options(classes, 0.5);
    for (int64_t c = 0; c < classes; ++c) info.class_names.push_back("c" + std::to_string(c));
    info.height = H;
    info.width = W;
    model::FuseNet net(info.options);
    net->forward(rgb, depth);  // move BatchNorm statistics
    net->eval();
    // The frozen export (mvcnet-export's default) and the plain one (--plain).
    model::save_torchscript(net, info,
                            (dir / ("model" + std::to_string(classes) + ".pt")).string());
    model::save_torchscript(net, info, (dir / ("plain" + std::to_string(classes) + ".pt")).string(),
                            model::InferenceGraph::plain);
    torch::NoGradGuard no_grad;
    auto scores = net->forward(rgb, depth).scores.back();
    expected.register_attribute("forward" + std::to_string(classes), c10::TensorType::get(),
                                scores);
    expected.register_attribute("fuse" + std::to_string(classes), c10::TensorType::get(),
                                model::bayesian_fuse(scores, depth, T, K, info.occlusion_tol));
  }
  expected.save((dir / "expected.pt").string());
  std::cout << "wrote " << dir << "\n";
  return 0;
}
