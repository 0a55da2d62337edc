#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>

#include "model_fixtures.h"
#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/model/torchscript_export.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

model::ModelInfo info_for(int64_t classes, int64_t H, int64_t W) {
  model::ModelInfo info;
  info.options = tiny_options(classes, 0.5);
  for (int64_t c = 0; c < classes; ++c) info.class_names.push_back("class" + std::to_string(c + 1));
  info.height = H;
  info.width = W;
  return info;
}

// Views of one keyframe: small motions with consistent depth.
struct Views {
  torch::Tensor rgb, depth, T, K;
};
Views make_views(int64_t N, int64_t H, int64_t W) {
  auto gen = at::detail::createCPUGenerator(4);
  Views v;
  v.rgb = torch::rand({N, 3, H, W}, gen);
  v.depth = smooth_depth(N, H, W);
  v.T = torch::eye(4).repeat({N, 1, 1});
  for (int64_t i = 1; i < N; ++i) v.T[i][0][3] = 0.01 * i;
  v.K = pinhole(H, W);
  return v;
}

// Both graphs an export can hold: the frozen one (BatchNorm folded into the convolutions,
// so equal within float rounding) and the plain one.
TEST(TorchScriptExport, ForwardAndFuseEqualTheCppModulesFor13And40Classes) {
  for (const auto graph : {model::InferenceGraph::frozen, model::InferenceGraph::plain})
    for (int64_t classes : {13, 40}) {
      SCOPED_TRACE(model::to_string(graph));
      const int64_t H = 40, W = 56;
      torch::manual_seed(classes);
      auto info = info_for(classes, H, W);
      model::FuseNet net(info.options);
      // Non-trivial BatchNorm statistics, then evaluation mode.
      for (int i = 0; i < 2; ++i) net->forward(torch::rand({2, 3, H, W}), smooth_depth(2, H, W));
      net->eval();
      const auto path =
          fs::temp_directory_path() / ("mvcnet_export_" + std::to_string(classes) + ".pt");
      model::save_torchscript(net, info, path.string(), graph);
      auto loaded = torch::jit::load(path.string());
      EXPECT_EQ(model::is_frozen(loaded), graph == model::InferenceGraph::frozen);
      // Frozen: the weights are graph constants, nothing is left to train.
      EXPECT_EQ(loaded.parameters().size() == 0, graph == model::InferenceGraph::frozen);

      auto views = make_views(4, H, W);
      torch::NoGradGuard no_grad;
      auto expected = net->forward(views.rgb, views.depth).scores.back();
      auto got = loaded.forward({views.rgb, views.depth}).toTensor();
      EXPECT_EQ(got.sizes(), torch::IntArrayRef({4, classes, H, W}));
      EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-5)) << (got - expected).abs().max();
      // Eval-mode determinism.
      EXPECT_TRUE(torch::equal(got, loaded.forward({views.rgb, views.depth}).toTensor()));

      auto fused = loaded.run_method("fuse", views.rgb, views.depth, views.T, views.K).toTensor();
      auto fused_cpp =
          model::bayesian_fuse(expected, views.depth, views.T, views.K, info.occlusion_tol);
      EXPECT_EQ(fused.sizes(), torch::IntArrayRef({1, classes, H, W}));
      EXPECT_TRUE(torch::allclose(fused, fused_cpp, 1e-5, 1e-4)) << (fused - fused_cpp).abs().max();
      // A single view fuses to itself.
      auto single = loaded
                        .run_method("fuse", views.rgb.slice(0, 0, 1), views.depth.slice(0, 0, 1),
                                    views.T.slice(0, 0, 1), views.K)
                        .toTensor();
      EXPECT_TRUE(torch::allclose(single, expected.slice(0, 0, 1), 1e-5, 1e-5));

      EXPECT_EQ(loaded.attr("num_classes").toInt(), classes);
      EXPECT_EQ(loaded.attr("class_names").toList().size(), static_cast<size_t>(classes));
      EXPECT_EQ(loaded.attr("height").toInt(), H);
      EXPECT_EQ(loaded.attr("depth_normalization").toStringRef(), "scale");
      // The wrong resolution is refused with a message that says which one is expected.
      try {
        loaded.forward({torch::rand({1, 3, H + 8, W}), smooth_depth(1, H + 8, W)});
        ADD_FAILURE() << "accepted the wrong resolution";
      } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("40x56"), std::string::npos) << e.what();
      }
      fs::remove(path);
    }
}

// What mvcnet-fuse runs by default (a checkpoint or plain export frozen at load) against
// what it ran before issue 15 (the C++ module, the export's own graph): probabilities
// within 1e-4, the same labels wherever the top two scores are not within rounding.
TEST(Predictor, TheFrozenGraphPredictsWhatThePlainOneDoes) {
  const int64_t H = 40, W = 56;
  auto info = info_for(13, H, W);
  torch::manual_seed(6);
  model::FuseNet net(info.options);
  for (int i = 0; i < 2; ++i) net->forward(torch::rand({2, 3, H, W}), smooth_depth(2, H, W));
  net->eval();
  const auto dir = fs::temp_directory_path() / "mvcnet_predictor_graph_test";
  fs::create_directories(dir);
  const auto ckpt = (dir / "model.ckpt").string(), plain = (dir / "plain.pt").string(),
             frozen = (dir / "frozen.pt").string();
  model::save_model_checkpoint(ckpt, net, info);
  model::save_torchscript(net, info, plain, model::InferenceGraph::plain);
  model::save_torchscript(net, info, frozen, model::InferenceGraph::frozen);
  // One copy of the weights: the frozen fuse calls the frozen forward (before, freezing
  // fuse with it kept a second, unfolded network: twice the plain file).
  EXPECT_LT(fs::file_size(frozen), 1.1 * fs::file_size(plain));
  const auto views = make_views(5, H, W);
  using G = model::InferenceGraph;
  auto reference = model::Predictor::load(ckpt, torch::kCPU, G::plain);
  EXPECT_EQ(reference->graph(), G::plain);
  const auto want = reference->scores(views.rgb, views.depth);
  const auto p_want = want.softmax(1);
  const auto top2 = std::get<0>(want.topk(2, 1));
  const auto clear = (top2.select(1, 0) - top2.select(1, 1)) > 1e-4;
  struct Case {
    std::string file;
    G requested, runs;
  };
  for (const auto& c : {Case{ckpt, G::frozen, G::frozen}, Case{plain, G::frozen, G::frozen},
                        Case{plain, G::plain, G::plain}, Case{frozen, G::plain, G::frozen},
                        Case{frozen, G::frozen, G::frozen}}) {
    SCOPED_TRACE(c.file + " as " + model::to_string(c.requested));
    auto p = model::Predictor::load(c.file, torch::kCPU, c.requested);
    EXPECT_EQ(p->graph(), c.runs);
    EXPECT_EQ(p->info().class_names, info.class_names);
    const auto got = p->scores(views.rgb, views.depth);
    if (c.runs == G::frozen) {
      EXPECT_EQ(got.suggest_memory_format(), torch::MemoryFormat::ChannelsLast);
    }
    EXPECT_LT((got.softmax(1) - p_want).abs().max().item<double>(), 1e-4);
    EXPECT_TRUE(
        torch::equal(got.argmax(1).masked_select(clear), want.argmax(1).masked_select(clear)));
  }
  fs::remove_all(dir);
}

TEST(ModelCheckpoint, Float64WeightsReadBackBitForBitWithIntegerBuffersIntact) {
  const int64_t H = 32, W = 48;
  auto info = info_for(13, H, W);
  torch::manual_seed(4);
  model::FuseNet net(info.options);
  model::move_to(*net, torch::kCPU, torch::kDouble);
  net->forward(torch::rand({2, 3, H, W}, torch::kDouble), smooth_depth(2, H, W).to(torch::kDouble));
  const auto ckpt = fs::temp_directory_path() / "mvcnet_checkpoint_f64_test.ckpt";
  model::save_model_checkpoint(ckpt.string(), net, info);
  auto [loaded, loaded_info] = model::load_model_checkpoint(ckpt.string());
  const auto buffers = loaded->named_buffers();
  for (const auto& b : net->named_buffers()) {
    EXPECT_EQ(buffers[b.key()].scalar_type(), b.value().scalar_type()) << b.key();
    EXPECT_TRUE(torch::equal(buffers[b.key()], b.value())) << b.key();
  }
  EXPECT_EQ(buffers["rgb1.bn0.num_batches_tracked"].item<int64_t>(), 1);
  const auto params = loaded->named_parameters();
  for (const auto& p : net->named_parameters())
    EXPECT_TRUE(torch::equal(params[p.key()], p.value())) << p.key();
  fs::remove(ckpt);
}

TEST(ModelCheckpoint, RoundTripAndExportTool) {
  const int64_t H = 32, W = 48;
  auto info = info_for(13, H, W);
  info.variant = "maxpool";
  torch::manual_seed(2);
  model::FuseNet net(info.options);
  net->forward(torch::rand({2, 3, H, W}), smooth_depth(2, H, W));  // move BN statistics
  net->eval();
  const auto dir = fs::temp_directory_path() / "mvcnet_checkpoint_test";
  fs::create_directories(dir);
  const auto ckpt = dir / "model.ckpt";
  model::save_model_checkpoint(ckpt.string(), net, info);
  auto [loaded, loaded_info] = model::load_model_checkpoint(ckpt.string());
  loaded->eval();
  EXPECT_EQ(loaded_info.class_names, info.class_names);
  EXPECT_EQ(loaded_info.variant, "maxpool");
  EXPECT_EQ(loaded_info.height, H);
  torch::NoGradGuard no_grad;
  auto x = torch::rand({1, 3, H, W});
  auto d = smooth_depth(1, H, W);
  EXPECT_TRUE(torch::equal(net->forward(x, d).scores.back(), loaded->forward(x, d).scores.back()));

  // The command-line tool, on the same checkpoint.
  const auto out = dir / "export";
  const std::string cmd = std::string(MVCNET_EXPORT_TOOL) + " --checkpoint " + ckpt.string() +
                          " --out " + out.string() + " > " + (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto module = torch::jit::load((out / "model.pt").string());
  EXPECT_TRUE(torch::allclose(module.forward({x, d}).toTensor(), net->forward(x, d).scores.back(),
                              1e-5, 1e-5));
  // Missing and corrupt checkpoints: errors name the file; nothing is written.
  const auto bad = dir / "corrupt.ckpt";
  std::ofstream(bad) << "garbage";
  try {
    model::load_model_checkpoint(bad.string());
    ADD_FAILURE() << "accepted a corrupt checkpoint";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.ckpt"), std::string::npos);
  }
  const auto none = dir / "none";
  const std::string bad_cmd = std::string(MVCNET_EXPORT_TOOL) + " --checkpoint " + bad.string() +
                              " --out " + none.string() + " > /dev/null 2>&1";
  EXPECT_NE(std::system(bad_cmd.c_str()), 0);
  EXPECT_FALSE(fs::exists(none));
  // Issue 14: --out equal to --checkpoint (also through another path to the same file)
  // replaced the training checkpoint. Refused, naming both; the checkpoint is intact.
  const auto bytes_before = fs::file_size(ckpt);
  for (const auto& same : {ckpt, dir / "." / ckpt.filename()}) {
    const auto log = dir / "same.txt";
    const std::string same_cmd = std::string(MVCNET_EXPORT_TOOL) + " --checkpoint " +
                                 ckpt.string() + " --out " + same.string() + " > " + log.string() +
                                 " 2>&1";
    EXPECT_NE(std::system(same_cmd.c_str()), 0);
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("is --checkpoint"), std::string::npos) << text;
    EXPECT_EQ(fs::file_size(ckpt), bytes_before);
    EXPECT_NO_THROW(model::load_model_checkpoint(ckpt.string()));
  }
  fs::remove_all(dir);
}

// Runs the export tool; returns its exit status, and its log in `log`.
int run_export(const std::string& args, const fs::path& dir, std::string* log) {
  const auto log_file = dir / "export_log.txt";
  const std::string cmd =
      std::string(MVCNET_EXPORT_TOOL) + " " + args + " > " + log_file.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  std::ifstream in(log_file);
  *log = std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return status;
}

std::string text_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// --out is the export's folder (OUT/model.pt, OUT/summary.json), by the output-folder
// rule: its own earlier export is replaced, a user's folder or another tool's run folder
// (with its last.pt) is refused and left as it was, and so is a file or the checkpoint.
TEST(ModelCheckpoint, ExportWritesIntoItsOwnOutputFolder) {
  auto info = info_for(13, 32, 48);
  torch::manual_seed(5);
  model::FuseNet net(info.options);
  const auto dir = fs::temp_directory_path() / "mvcnet_export_out_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "run" / "checkpoints");
  const auto ckpt = dir / "model.ckpt";
  model::save_model_checkpoint(ckpt.string(), net, info);
  std::string log;
  const auto out = dir / "export";
  ASSERT_EQ(run_export("--checkpoint " + ckpt.string() + " --out " + out.string(), dir, &log), 0)
      << log;
  EXPECT_TRUE(model::is_export_written_by((out / "model.pt").string(), "mvcnet-export"));
  EXPECT_FALSE(model::is_export_written_by((out / "model.pt").string(), "mvcnet-train"));
  const std::string summary = text_of(out / "summary.json");
  EXPECT_NE(summary.find("\"provenance\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"variant\": \"" + info.variant + "\""), std::string::npos) << summary;
  ASSERT_EQ(run_export("--checkpoint " + ckpt.string() + " --out " + out.string(), dir, &log), 0);
  EXPECT_NE(log.find("replacing the earlier outputs of mvcnet-export"), std::string::npos) << log;
  // A user's folder, another tool's run folder, a file and the checkpoint: refused.
  fs::create_directories(dir / "notes");
  std::ofstream(dir / "notes" / "mine.txt") << "mine";
  std::ofstream(dir / "run" / ".mvcnet-output") << "mvcnet-train\n";
  std::ofstream(dir / "run" / "checkpoints" / "last.pt") << "a run's checkpoint";
  std::ofstream(dir / "file.pt") << "a file";
  for (const auto& [target, needle] : std::vector<std::pair<fs::path, std::string>>{
           {dir / "notes", "was not written by mvcnet-export"},
           {dir / "run", "was not written by mvcnet-export"},
           {dir / "file.pt", "exists and is not a folder"},
           {ckpt, "is --checkpoint"},
           {dir, "holds --checkpoint"}}) {
    EXPECT_EQ(run_export("--checkpoint " + ckpt.string() + " --out " + target.string(), dir, &log),
              1 << 8)
        << target;
    EXPECT_NE(log.find(needle), std::string::npos) << log;
  }
  EXPECT_EQ(text_of(dir / "notes" / "mine.txt"), "mine");
  EXPECT_EQ(text_of(dir / "run" / "checkpoints" / "last.pt"), "a run's checkpoint");
  EXPECT_EQ(text_of(dir / "file.pt"), "a file");
  EXPECT_NO_THROW(model::load_model_checkpoint(ckpt.string()));
  fs::remove_all(dir);
}

// Issue 29: a train.dtype float64 checkpoint could not be exported ("Input type (float)
// and bias type (double) should be the same"). Exports are float32, frozen and plain.
TEST(ModelCheckpoint, AFloat64CheckpointExportsAsFloat32) {
  const int64_t H = 32, W = 48;
  auto info = info_for(13, H, W);
  torch::manual_seed(6);
  model::FuseNet net(info.options);
  model::move_to(*net, torch::kCPU, torch::kDouble);
  net->eval();
  const auto dir = fs::temp_directory_path() / "mvcnet_export_f64_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto ckpt = dir / "model.ckpt";
  model::save_model_checkpoint(ckpt.string(), net, info);
  // Refused by the library, not converted behind the caller's back.
  EXPECT_THROW(model::save_torchscript(net, info, (dir / "direct.pt").string()),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "direct.pt"));
  torch::NoGradGuard no_grad;
  const auto x = torch::rand({1, 3, H, W}, torch::kDouble);
  const auto d = smooth_depth(1, H, W).to(torch::kDouble);
  const auto want = net->forward(x, d).scores.back().to(torch::kFloat);
  for (const std::string flag : {"", " --plain"}) {
    const auto out = dir / ("export" + std::to_string(flag.size()));
    std::string log;
    ASSERT_EQ(
        run_export("--checkpoint " + ckpt.string() + " --out " + out.string() + flag, dir, &log), 0)
        << log;
    EXPECT_NE(log.find("exported as float32"), std::string::npos) << log;
    auto module = torch::jit::load((out / "model.pt").string());
    const auto got = module.forward({x.to(torch::kFloat), d.to(torch::kFloat)}).toTensor();
    EXPECT_LT((got - want).abs().max().item<double>(), 1e-3) << flag;
  }
  fs::remove_all(dir);
}

// Issue 14, found by the checkpoint fuzz target: LibTorch does not check its records'
// CRC-32, and one changed byte in a TorchScript source record crashed its parser. Every
// model file is checked first: a damaged one is refused naming the file and the record.
TEST(ModelCheckpoint, ADamagedRecordIsRefusedBeforeLibTorchParsesIt) {
  auto info = info_for(13, 32, 48);
  torch::manual_seed(2);
  model::FuseNet net(info.options);
  const auto dir = fs::temp_directory_path() / "mvcnet_damaged_test";
  fs::create_directories(dir);
  for (const bool script : {true, false}) {
    const auto file = (dir / (script ? "export.pt" : "model.ckpt")).string();
    if (script)
      model::save_torchscript(net, info, file);
    else
      model::save_model_checkpoint(file, net, info);
    std::string bytes;
    {
      std::ifstream in(file, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    // A byte in the middle: inside the weights' records.
    bytes[bytes.size() / 2] ^= 0x20;
    std::ofstream(file, std::ios::binary) << bytes;
    for (const auto& load : std::vector<std::function<void()>>{
             [&] { model::Predictor::load(file); }, [&] { model::load_model_checkpoint(file); }}) {
      try {
        load();
        ADD_FAILURE() << "read a damaged " << file;
      } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(file + ": damaged model file ("), std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find("fails its CRC-32 check"), std::string::npos);
      }
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcnet::test
