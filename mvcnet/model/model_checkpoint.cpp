#include "mvcnet/model/model_checkpoint.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/zip_integrity.h"
#include "mvcnet/model/device.h"

namespace mvcnet::model {
namespace {

constexpr int64_t kFormatVersion = 1;

c10::IValue read_value(torch::serialize::InputArchive& a, const std::string& key,
                       const std::string& source) {
  c10::IValue v;
  if (!a.try_read(key, v)) throw std::runtime_error(source + ": checkpoint has no '" + key + "'");
  return v;
}

}  // namespace

void write_model(torch::serialize::OutputArchive& archive, FuseNet& net, const ModelInfo& info) {
  info.validate();
  const auto& o = info.options;
  archive.write("info.format_version", c10::IValue(kFormatVersion));
  // The weights' type: the reader must build its network in it before loading them
  // (loading float64 weights into float32 tensors reinterprets their bytes).
  archive.write("info.dtype",
                c10::IValue(std::string(c10::toString(net->parameters().front().scalar_type()))));
  archive.write("info.num_classes", c10::IValue(o.num_classes));
  archive.write("info.width_multiplier", c10::IValue(o.width));
  archive.write("info.fused_blocks", c10::IValue(o.fused_blocks));
  archive.write("info.dropout", c10::IValue(o.dropout));
  archive.write("info.rgb_mean",
                c10::IValue(std::vector<double>(o.rgb_mean.begin(), o.rgb_mean.end())));
  archive.write("info.rgb_std",
                c10::IValue(std::vector<double>(o.rgb_std.begin(), o.rgb_std.end())));
  archive.write("info.depth_normalization", c10::IValue(to_string(o.depth_normalization)));
  archive.write("info.max_depth", c10::IValue(o.max_depth));
  archive.write("info.class_names", c10::IValue(c10::List<std::string>(info.class_names)));
  archive.write("info.height", c10::IValue(info.height));
  archive.write("info.width", c10::IValue(info.width));
  archive.write("info.occlusion_tol", c10::IValue(info.occlusion_tol));
  archive.write("info.variant", c10::IValue(info.variant));
  torch::serialize::OutputArchive weights;
  net->save(weights);
  archive.write("model", weights);
}

std::pair<FuseNet, ModelInfo> read_model(torch::serialize::InputArchive& a,
                                         const std::string& source) {
  const int64_t version = read_value(a, "info.format_version", source).toInt();
  if (version != kFormatVersion)
    throw std::runtime_error(source + ": checkpoint format version " + std::to_string(version) +
                             ", this build reads version " + std::to_string(kFormatVersion));
  ModelInfo info;
  auto& o = info.options;
  o.num_classes = read_value(a, "info.num_classes", source).toInt();
  o.width = read_value(a, "info.width_multiplier", source).toDouble();
  o.fused_blocks = read_value(a, "info.fused_blocks", source).toInt();
  o.dropout = read_value(a, "info.dropout", source).toDouble();
  auto mean = read_value(a, "info.rgb_mean", source).toDoubleVector();
  auto stdv = read_value(a, "info.rgb_std", source).toDoubleVector();
  if (mean.size() != 3 || stdv.size() != 3)
    throw std::runtime_error(source + ": 'info.rgb_mean' and 'info.rgb_std' need 3 values");
  std::copy(mean.begin(), mean.end(), o.rgb_mean.begin());
  std::copy(stdv.begin(), stdv.end(), o.rgb_std.begin());
  o.depth_normalization = depth_normalization_from_string(
      read_value(a, "info.depth_normalization", source).toStringRef());
  o.max_depth = read_value(a, "info.max_depth", source).toDouble();
  for (const auto& n : read_value(a, "info.class_names", source).toList())
    info.class_names.push_back(static_cast<c10::IValue>(n).toStringRef());
  info.height = read_value(a, "info.height", source).toInt();
  info.width = read_value(a, "info.width", source).toInt();
  info.occlusion_tol = read_value(a, "info.occlusion_tol", source).toDouble();
  info.variant = read_value(a, "info.variant", source).toStringRef();
  try {
    info.validate();
  } catch (const std::exception& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  FuseNet net(info.options);
  c10::IValue dtype;  // absent in checkpoints before float64 training: float32
  if (a.try_read("info.dtype", dtype) && dtype.toStringRef() != "Float") {
    if (dtype.toStringRef() != "Double")
      throw std::runtime_error(source + ": weights of type " + dtype.toStringRef() +
                               " (expected Float or Double)");
    move_to(*net, torch::kCPU, torch::kDouble);
  }
  torch::serialize::InputArchive weights;
  if (!a.try_read("model", weights))
    throw std::runtime_error(source + ": checkpoint has no 'model'");
  try {
    net->load(weights);
  } catch (const c10::Error& e) {
    throw std::runtime_error(source + ": the weights do not match the recorded architecture: " +
                             e.what_without_backtrace());
  }
  return {net, info};
}

void save_model_checkpoint(const std::string& path, FuseNet& net, const ModelInfo& info) {
  torch::serialize::OutputArchive archive;
  write_model(archive, net, info);
  std::ostringstream bytes;
  archive.save_to(bytes);
  io::write_bytes_atomically(path, bytes.str());
}

torch::serialize::InputArchive open_archive(const std::string& path, const torch::Device& device) {
  if (!std::filesystem::is_regular_file(path))
    throw std::runtime_error(path + ": file does not exist");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream contents;
  contents << in.rdbuf();
  if (!in) throw std::runtime_error(path + ": cannot read");
  return open_archive_bytes(path, contents.str(), device);
}

torch::serialize::InputArchive open_archive_bytes(const std::string& path,
                                                  const std::string& contents,
                                                  const torch::Device& device) {
  io::check_zip_integrity(contents, path);  // before LibTorch parses any of it
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(contents.data(), contents.size(), device);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": neither a checkpoint nor a TorchScript model (" +
                             e.what_without_backtrace() + ")");
  }
  return archive;
}

std::pair<FuseNet, ModelInfo> load_model_checkpoint(const std::string& path) {
  auto archive = open_archive(path);
  return read_model(archive, path);
}

}  // namespace mvcnet::model
