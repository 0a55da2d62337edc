#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mvcnet/model/vgg16_import.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

// Writes, with Debian's python3-torch, a state dict in torchvision's vgg16 layout
// holding random values (plus the classifier keys torchvision also has).
// drop / reshape: a key to leave out or to give a wrong shape.
fs::path write_vgg16(const std::string& name, const std::string& drop = "",
                     const std::string& reshape = "") {
  const fs::path dir = fs::temp_directory_path() / "mvcnet_vgg16_test";
  fs::create_directories(dir);
  const fs::path out = dir / name, script = dir / (name + ".py");
  std::ofstream(script)
      << "import torch\n"
         "torch.manual_seed(0)\n"
         "cfg = [(0,3,64),(2,64,64),(5,64,128),(7,128,128),(10,128,256),(12,256,256),"
         "(14,256,256),(17,256,512),(19,512,512),(21,512,512),(24,512,512),(26,512,512),(28,512,"
         "512)]\n"
         "sd = {}\n"
         "for i, cin, cout in cfg:\n"
         "    sd[f'features.{i}.weight'] = torch.randn(cout, cin, 3, 3)\n"
         "    sd[f'features.{i}.bias'] = torch.randn(cout)\n"
         "sd['classifier.0.weight'] = torch.randn(8, 8)\n"
         "drop, reshape = '"
      << drop << "', '" << reshape
      << "'\n"
         "if drop: del sd[drop]\n"
         "if reshape: sd[reshape] = torch.randn(7)\n"
         "torch.save(sd, '"
      << out.string() << "')\n";
  const std::string cmd = "/usr/bin/python3 " + script.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return out;
}

TEST(Vgg16Import, CopiesBothEncodersAndAveragesTheDepthInputKernel) {
  const auto path = write_vgg16("vgg16.pth");
  model::FuseNet net(model::FuseNetOptions{});
  auto decoder_before = net->decoder()[0]->convs()[0]->weight.clone();
  model::load_vgg16(net, path.string());
  // Read the file back independently.
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto dict = torch::pickle_load(bytes).toGenericDict();
  auto w0 = dict.at("features.0.weight").toTensor();
  auto w28 = dict.at("features.28.weight").toTensor();
  auto w12 = dict.at("features.12.weight").toTensor();
  EXPECT_TRUE(torch::equal(net->rgb_encoder()[0]->convs()[0]->weight, w0));
  EXPECT_TRUE(torch::equal(net->rgb_encoder()[4]->convs()[2]->weight, w28));
  EXPECT_TRUE(torch::equal(net->rgb_encoder()[2]->convs()[1]->weight, w12));
  EXPECT_TRUE(torch::equal(net->depth_encoder()[2]->convs()[1]->weight, w12));
  EXPECT_TRUE(torch::allclose(net->depth_encoder()[0]->convs()[0]->weight, w0.mean(1, true)));
  EXPECT_TRUE(torch::equal(net->depth_encoder()[0]->convs()[0]->bias,
                           dict.at("features.0.bias").toTensor()));
  EXPECT_TRUE(torch::equal(net->decoder()[0]->convs()[0]->weight, decoder_before));
}

TEST(Vgg16Import, MissingKeysWrongShapesAndBadFilesAreRefusedByName) {
  model::FuseNet net(model::FuseNetOptions{});
  auto expect_error = [&](const fs::path& p, const std::string& needle) {
    try {
      model::load_vgg16(net, p.string());
      ADD_FAILURE() << "accepted " << p;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(write_vgg16("missing.pth", "features.17.weight"), "features.17.weight");
  expect_error(write_vgg16("shape.pth", "", "features.5.bias"), "features.5.bias");
  expect_error(fs::temp_directory_path() / "no_such_vgg16.pth", "cannot open");
  const auto junk = fs::temp_directory_path() / "mvcnet_vgg16_test" / "junk.pth";
  std::ofstream(junk) << "not a pickle";
  expect_error(junk, "torch.save");
  model::FuseNetOptions narrow;
  narrow.width = 0.5;
  model::FuseNet small(narrow);
  EXPECT_THROW(model::load_vgg16(small, write_vgg16("vgg16.pth").string()), std::runtime_error);
}

}  // namespace
}  // namespace mvcnet::test
