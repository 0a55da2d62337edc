// Writes an untrained FuseNet export (random weights) of a given width and resolution:
// mvcnet-live's timing at 320x240 with a full-width network, where no trained one exists
// here (a network's speed does not depend on its weights; its labels do, so no score is
// taken from it). Usage: mvcnet_bench_live_model --width 1.0 --image-width 320
// --image-height 240 --out model.pt
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <iostream>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/model_info.h"
#include "mvcnet/model/torchscript_export.h"

int main(int argc, char** argv) {
  CLI::App app("an untrained FuseNet export for mvcnet-live's benchmark");
  double width = 1.0;
  int64_t image_width = 320, image_height = 240;
  std::string out;
  app.add_option("--width", width, "channel width (1.0: VGG16's)")->capture_default_str();
  app.add_option("--image-width", image_width)->capture_default_str();
  app.add_option("--image-height", image_height)->capture_default_str();
  app.add_option("--out", out)->required();
  CLI11_PARSE(app, argc, argv);
  using namespace mvcnet;
  torch::manual_seed(0);
  model::ModelInfo info;
  info.options.width = width;
  info.class_names = model::nyu13_class_names();
  info.width = image_width;
  info.height = image_height;
  model::FuseNet net(info.options);
  net->eval();
  model::save_torchscript(net, info, out);
  std::cout << "wrote " << out << " (FuseNet, width " << width << ", " << image_width << "x"
            << image_height << ", untrained)\n";
  return 0;
}
