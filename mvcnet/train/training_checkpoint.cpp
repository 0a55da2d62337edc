#include "mvcnet/train/training_checkpoint.h"

#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/model/model_checkpoint.h"

namespace mvcnet::train {
namespace {

c10::IValue need(torch::serialize::InputArchive& a, const std::string& key,
                 const std::string& path) {
  c10::IValue v;
  if (!a.try_read(key, v))
    throw std::runtime_error(path + ": not a training checkpoint (no '" + key + "')");
  return v;
}

torch::Tensor to_tensor(const std::vector<double>& v) {
  return torch::tensor(v.empty() ? std::vector<double>{} : v, torch::kDouble);
}

std::vector<double> from_tensor(const torch::Tensor& t) {
  auto c = t.to(torch::kCPU, torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

}  // namespace

void save_training_checkpoint(const std::string& path, model::FuseNet& net,
                              const model::ModelInfo& info, torch::optim::Optimizer& optimizer,
                              const TrainingProgress& s) {
  torch::serialize::OutputArchive a;
  model::write_model(a, net, info);
  torch::serialize::OutputArchive opt;
  optimizer.save(opt);
  a.write("optimizer", opt);
  a.write("trainer.iteration", c10::IValue(s.iteration));
  a.write("trainer.epoch", c10::IValue(s.epoch));
  a.write("trainer.batch", c10::IValue(s.batch));
  a.write("trainer.best_miou", c10::IValue(s.stopping.best));
  a.write("trainer.best_iteration", c10::IValue(s.stopping.best_iteration));
  a.write("trainer.stopping_reference", c10::IValue(s.stopping.reference));
  a.write("trainer.stale_validations", c10::IValue(s.stopping.stale));
  a.write("trainer.stop_reason", c10::IValue(s.stop_reason));
  a.write("trainer.elapsed_s", c10::IValue(s.elapsed_s));
  a.write("trainer.history", c10::IValue(c10::List<std::string>(s.history)));
  a.write("trainer.train_curve", to_tensor(s.train_curve));
  a.write("trainer.val_curve", to_tensor(s.val_curve));
  a.write("trainer.config", c10::IValue(s.config));
  a.write("trainer.rng", s.rng);
  a.write("trainer.world_size", c10::IValue(s.world_size));
  a.write("trainer.rank_rng",
          c10::IValue(c10::List<torch::Tensor>(
              s.rank_rng.empty() ? std::vector<torch::Tensor>{s.rng} : s.rank_rng)));
  a.write("trainer.open_interval", to_tensor(s.open_interval));
  std::ostringstream bytes;  // see io::write_bytes_atomically
  a.save_to(bytes);
  io::write_bytes_atomically(path, bytes.str());
}

LoadedCheckpoint load_training_checkpoint(
    const std::string& path,
    const std::function<torch::optim::Optimizer&(model::FuseNet&)>& optimizer_for,
    const torch::Device& device, const std::string* contents) {
  auto a = contents ? model::open_archive_bytes(path, *contents, device)
                    : model::open_archive(path, device);
  LoadedCheckpoint c;
  auto& s = c.progress;
  s.iteration = need(a, "trainer.iteration", path).toInt();
  s.epoch = need(a, "trainer.epoch", path).toInt();
  s.batch = need(a, "trainer.batch", path).toInt();
  s.stopping.best = need(a, "trainer.best_miou", path).toDouble();
  s.stopping.best_iteration = need(a, "trainer.best_iteration", path).toInt();
  s.elapsed_s = need(a, "trainer.elapsed_s", path).toDouble();
  for (const auto& h : need(a, "trainer.history", path).toList())
    s.history.push_back(static_cast<c10::IValue>(h).toStringRef());
  s.train_curve = from_tensor(need(a, "trainer.train_curve", path).toTensor());
  s.val_curve = from_tensor(need(a, "trainer.val_curve", path).toTensor());
  s.config = need(a, "trainer.config", path).toStringRef();
  s.rng = need(a, "trainer.rng", path).toTensor().cpu();  // the CPU generator's state
  c10::IValue v;
  s.world_size = a.try_read("trainer.world_size", v) ? v.toInt() : 1;  // older: one process
  if (a.try_read("trainer.rank_rng", v))
    for (const auto& t : v.toTensorList())
      s.rank_rng.push_back(static_cast<torch::Tensor>(t).cpu());
  else
    s.rank_rng = {s.rng};
  // Checkpoints older than the stopping rule: every gain counted (the reference is the
  // best), and the validations since the best are those after it on the curve
  // (quadruples of iteration, pixel acc, class acc, mIoU).
  auto& rule = s.stopping;
  if (a.try_read("trainer.stopping_reference", v)) {
    rule.reference = v.toDouble();
    rule.stale = need(a, "trainer.stale_validations", path).toInt();
  } else {
    rule.reference = rule.best;
    for (size_t i = 0; i + 3 < s.val_curve.size(); i += 4)
      rule.stale += int64_t(s.val_curve[i]) > rule.best_iteration;
  }
  if (a.try_read("trainer.stop_reason", v)) {
    try {
      s.stop_reason = to_string(stop_reason_from_string(v.toStringRef()));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ": trainer.stop_reason: " + e.what());
    }
  }
  if (a.try_read("trainer.open_interval", v))  // older checkpoints: the window restarts
    s.open_interval = from_tensor(v.toTensor());
  if (int64_t(s.rank_rng.size()) != s.world_size)
    throw std::runtime_error(path + ": holds " + std::to_string(s.rank_rng.size()) +
                             " ranks' generator states for a run of " +
                             std::to_string(s.world_size) + " processes");
  std::tie(c.net, c.info) = model::read_model(a, path);
  torch::serialize::InputArchive opt;
  if (!a.try_read("optimizer", opt))
    throw std::runtime_error(path + ": not a training checkpoint (no 'optimizer')");
  try {
    optimizer_for(c.net).load(opt);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path +
                             ": optimiser state does not match: " + e.what_without_backtrace());
  }
  return c;
}

int64_t checkpoint_iteration(const std::string& path) {
  auto a = model::open_archive(path);
  model::read_model(a, path);
  return need(a, "trainer.iteration", path).toInt();
}

std::string checkpoint_config(const std::string& path) {
  auto a = model::open_archive(path);
  return need(a, "trainer.config", path).toStringRef();
}

}  // namespace mvcnet::train
