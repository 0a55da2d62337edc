#include "mvcnet/train/trainer.h"

#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "mvcnet/data/splits.h"
#include "mvcnet/data/synth/random.h"
#include "mvcnet/dist/replica_check.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"
#include "mvcnet/model/vgg16_import.h"
#include "mvcnet/model/weight_init.h"
#include "mvcnet/train/config_difference.h"
#include "mvcnet/train/training_curves.h"
#include "mvcnet/train/validation.h"

namespace mvcnet::train {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char* kScaleNames[] = {"1/16", "1/8", "1/4", "1/2", "1/1"};
// Keyframes per validation batch: small enough for full-width models on a laptop.
constexpr int64_t kValidationBatch = 4;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

torch::Tensor rng_state() {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  return gen.get_state();
}

void set_rng_state(const torch::Tensor& state) {
  auto gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(state);
}

// Median-frequency class weights over the training keyframes' labels.
torch::Tensor class_weights_of(const data::SequenceDataset& d, int64_t K) {
  std::vector<double> pixels(K, 0), image_pixels(K, 0);
  for (int64_t i = 0; i < d.size(); ++i) {
    const auto counts = torch::bincount(d.keyframe(i).labels.flatten(), {}, K + 1);
    const auto c = counts.accessor<int64_t, 1>();
    const double total = double(d.width() * d.height());
    for (int64_t k = 1; k <= K; ++k)
      if (c[k] > 0) pixels[k - 1] += double(c[k]), image_pixels[k - 1] += total;
  }
  return model::median_frequency_weights(pixels, image_pixels);  // load_data: some labelled
}

// The model's view of the other ranks: sums through the process group.
class WorldReplicas : public model::ReplicaGroup {
 public:
  explicit WorldReplicas(std::shared_ptr<dist::World> world) : world_(std::move(world)) {}
  int64_t size() const override { return world_->size(); }
  void sum(torch::Tensor& t) override { world_->sum(t); }

 private:
  std::shared_ptr<dist::World> world_;
};

// "cuda" in a run of several processes is each rank's own GPU, cuda:LOCAL_RANK (as
// torchrun users set it); a device with an index is taken as given.
torch::Device device_of_rank(const torch::Device& d, const dist::Environment& env) {
  if (d.is_cuda() && !d.has_index() && env.distributed())
    return torch::Device(torch::kCUDA, c10::DeviceIndex(env.local_rank));
  return d;
}

std::vector<std::pair<std::string, torch::Tensor>> state_tensors(model::FuseNet& net) {
  std::vector<std::pair<std::string, torch::Tensor>> all;
  for (const auto& p : net->named_parameters()) all.emplace_back(p.key(), p.value());
  for (const auto& b : net->named_buffers()) all.emplace_back(b.key(), b.value());
  return all;
}

std::string rng_bytes(const torch::Tensor& state) {
  const auto c = state.contiguous();
  return std::string(static_cast<const char*>(c.data_ptr()), size_t(c.numel()));
}

torch::Tensor rng_tensor(const std::string& bytes) {
  auto t = torch::empty({int64_t(bytes.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr(), bytes.data(), bytes.size());
  return t;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

data::MultiViewBatch to_device(data::MultiViewBatch b, const torch::Device& dev,
                               torch::Dtype dtype) {
  for (auto* t : {&b.key_rgb, &b.key_depth, &b.key_labels, &b.key_K, &b.frame_rgb, &b.frame_depth,
                  &b.T_frame_key, &b.frame_K})
    if (t->defined()) {
      *t = model::to_device(*t, dev);
      if (t->is_floating_point()) *t = t->to(dtype);
    }
  return b;
}

std::unique_ptr<data::SequenceDataset> dataset_of(const std::vector<std::string>& folders,
                                                  const std::string& split, const char* key,
                                                  const model::ModelInfo& info) {
  const auto files = data::split_sequence_files(folders, split);
  if (files.empty())
    throw std::runtime_error(std::string(key) + ": no sequence files found (split '" + split +
                             "')");
  auto set = std::make_unique<data::SequenceDataset>(files, info.width, info.height);
  // One entry per keyframe: a folder given twice, or a copied sequence file, would weigh
  // its keyframes double.
  std::map<std::string, std::string> names;
  for (int64_t i = 0; i < set->size(); ++i) {
    const auto name = io::keyframe_name(set->file(i), set->sequence(i));
    if (const auto [at, fresh] = names.emplace(name, set->file(i)); !fresh)
      throw std::runtime_error(std::string(key) + ": " + set->file(i) + " and " + at->second +
                               " both hold keyframe '" + name +
                               "' (a folder given twice, or a copied sequence file): each "
                               "keyframe is trained on once");
  }
  return set;
}

}  // namespace

void StepStats::add(const StepStats& step) {
  steps += step.steps;
  loss += step.loss;
  scale_losses.resize(std::max(scale_losses.size(), step.scale_losses.size()), 0);
  for (size_t k = 0; k < step.scale_losses.size(); ++k) scale_losses[k] += step.scale_losses[k];
  correct += step.correct;
  labelled += step.labelled;
  images += step.images;
  seconds += step.seconds;
  allreduce_seconds += step.allreduce_seconds;
}

std::vector<double> StepStats::pack() const {
  std::vector<double> v{double(steps),  loss,    double(correct),  double(labelled),
                        double(images), seconds, allreduce_seconds};
  v.insert(v.end(), scale_losses.begin(), scale_losses.end());
  return v;
}

StepStats StepStats::unpack(const std::vector<double>& v) {
  StepStats s;
  if (v.size() < 7) return s;
  s.steps = int64_t(v[0]), s.loss = v[1], s.correct = int64_t(v[2]), s.labelled = int64_t(v[3]);
  s.images = int64_t(v[4]), s.seconds = v[5], s.allreduce_seconds = v[6];
  s.scale_losses.assign(v.begin() + 7, v.end());
  return s;
}

void check_finite_losses(int64_t iteration, const std::vector<double>& scale_losses,
                         const std::string& last_checkpoint) {
  for (size_t s = 0; s < scale_losses.size(); ++s)
    if (!std::isfinite(scale_losses[s]))
      throw TrainingDiverged("training diverged at iteration " + std::to_string(iteration) +
                             ": the loss at scale " + std::to_string(s) + " (" +
                             (s < 5 ? kScaleNames[s] : "?") + " resolution) is " +
                             std::to_string(scale_losses[s]) + "; the last good checkpoint is " +
                             last_checkpoint + " (lower train.lr?)");
}

Trainer::Trainer(const TrainConfig& config, const TrainOptions& options)
    : config_(config),
      options_(options),
      env_(dist::read_environment()),
      device_(device_of_rank(model::parse_device(config.device), env_)),
      dtype_(config.dtype == "float64" ? torch::kDouble : torch::kFloat) {
  at::set_num_threads(dist::threads_per_process(config_.threads, env_));
  world_ = dist::World::join(env_, {config_.dist_backend, config_.dist_timeout_s, device_});
  sync_bn_ = world_->size() > 1 && config_.sync_bn != "false" && config_.batch_norm != "frozen";
  // Collectives first, then the phase that may fail (together: every rank agrees on the
  // outcome), so that a rank that fails never skips a collective the others enter.
  const auto configs = world_->all_gather(options_.config_yaml);
  const auto runs = world_->all_gather(std::string(options_.resume ? "--resume" : "") +
                                       " --stop-after " + std::to_string(options_.stop_after));
  together("checking the config", [&] {
    for (size_t r = 0; r < configs.size(); ++r)
      if (configs[r] != configs[0])
        throw std::runtime_error("rank " + std::to_string(r) + "'s resolved config differs from " +
                                 "rank 0's (" + config_difference(configs[0], configs[r]) +
                                 "): every rank must run the same config");
    for (size_t r = 0; r < runs.size(); ++r)
      if (runs[r] != runs[0])
        throw std::runtime_error("rank " + std::to_string(r) + " runs with '" + runs[r] +
                                 "', rank 0 with '" + runs[0] +
                                 "': every rank needs the same command line");
  });
  together("preparing the run folder", [&] { prepare_run_folder(); });
  together("loading the data", [&] { load_data(); });
  std::string files;
  for (const auto* set : {train_set_.get(), val_set_.get()})
    for (int64_t i = 0; set && i < set->size(); ++i) files += set->file(i) + "\n";
  const auto all_files = world_->all_gather(files);
  together("checking the data", [&] {
    for (size_t r = 0; r < all_files.size(); ++r)
      if (all_files[r] != all_files[0])
        throw std::runtime_error("rank " + std::to_string(r) +
                                 " found other sequence files than rank 0 (every machine needs "
                                 "the same data at the config's paths)");
  });
  share_checkpoint();
  together("building the model", [&] { build(); });
  synchronise();
}

void Trainer::share_checkpoint() {
  if (!options_.resume || world_->size() == 1) return;
  auto size = torch::full({1}, int64_t(resume_bytes_.size()), torch::kLong);
  std::vector<torch::Tensor> t{size};
  world_->broadcast(t);
  auto bytes = torch::empty({t[0].item<int64_t>()}, torch::kUInt8);
  if (world_->leader()) std::memcpy(bytes.data_ptr(), resume_bytes_.data(), resume_bytes_.size());
  std::vector<torch::Tensor> b{bytes};
  world_->broadcast(b);
  resume_bytes_.assign(static_cast<const char*>(b[0].data_ptr()), size_t(b[0].numel()));
}

void Trainer::synchronise() {
  // Every rank starts from rank 0's weights and buffers (they are equal already, by the
  // seed or the checkpoint: the broadcast makes it the contract, as in DDP).
  auto tensors = state_tensors(state_.net);
  std::vector<torch::Tensor> all;
  for (auto& [name, t] : tensors) all.push_back(t.data());
  world_->broadcast(all);
  // Each rank its own random stream from here (dropout masks differ between ranks); a
  // resumed run has each rank's stream from the checkpoint.
  if (world_->size() > 1 && !options_.resume)
    torch::manual_seed(
        int64_t(data::synth::mix64(config_.seed ^ (uint64_t(world_->rank()) << 32)) >> 1));
}

void Trainer::together(const std::string& what, const std::function<void()>& phase) {
  std::string error;
  try {
    phase();
  } catch (const std::exception& e) {
    error = e.what();
    if (world_->size() == 1) throw;
  }
  world_->agree(what, error);
}

Trainer::~Trainer() = default;

std::vector<fs::path> check_run_folder(const TrainConfig& config, bool resume, bool check_lock) {
  const fs::path out(config.output);
  const std::string last = (out / "checkpoints" / "last.pt").string();
  for (const auto& [folders, key] :
       {std::pair{&config.train, "data.train"}, {&config.val, "data.val"}})
    for (const auto& folder : *folders)
      io::check_not_input(out.string(), "run.output", {folder, key});
  if (fs::exists(out) && !fs::is_directory(out))
    throw std::runtime_error(config.output + " (run.output): exists and is not a folder");
  if (check_lock) io::check_not_locked(out.string(), "run.output");
  if (!resume && fs::exists(last))
    throw std::runtime_error(config.output + ": holds a run already (" + last +
                             "); pass --resume to continue it or choose another run.output");
  if (resume && !fs::exists(last))
    throw std::runtime_error(config.output + ": nothing to resume (no " + last + ")");
  // A fresh run starts in an empty folder: files of another run (a best.pt, a model.pt)
  // would otherwise be mixed with this one's, or exported as its result. What a run
  // writes before its first checkpoint (it was stopped before one) is replaced.
  std::vector<fs::path> old;
  if (resume || !fs::exists(out)) return old;
  static const std::set<std::string> replaced = {"config.resolved.yaml", "metrics.jsonl",
                                                 "curves.png"};
  for (const auto& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name == ".lock" || name == "logs") continue;  // ours, the launcher's (this run)
    if (replaced.count(name) || (name == "checkpoints" && fs::is_empty(entry.path()))) {
      old.push_back(entry.path());
      continue;
    }
    throw std::runtime_error(config.output + ": is not empty (" + entry.path().string() +
                             "); choose another run.output or remove it");
  }
  return old;
}

// Locks the run folder for this run; refuses to overwrite a run (or to resume a missing
// one); creates the folders and removes the temporary files a killed run left.
void Trainer::prepare_run_folder() {
  const fs::path out(config_.output), checkpoints = out / "checkpoints";
  out_ = out.string();
  last_path_ = (checkpoints / "last.pt").string();
  best_path_ = (checkpoints / "best.pt").string();
  if (!world_->leader()) return;               // rank 0 alone writes the run folder
  check_run_folder(config_, options_.resume);  // before the lock creates the folder
  lock_.emplace(out_, "run.output");
  for (const auto& folder : {out, checkpoints})
    for (const auto& name : io::remove_stale_temporaries(folder.string()))
      spdlog::info("removed {}, left by a run that was stopped while writing it",
                   (folder / name).string());
  const auto old = check_run_folder(config_, options_.resume, /*check_lock=*/false);
  if (!old.empty())
    spdlog::info("run.output {}: replacing the {} files of a run stopped before its first "
                 "checkpoint",
                 out_, old.size());
  for (const auto& p : old) fs::remove_all(p);
  fs::create_directories(checkpoints);
  // A validated run's best.pt is what it exports at the end: a damaged one is found now,
  // not after the remaining iterations.
  if (options_.resume && fs::exists(best_path_)) {
    try {
      best_on_disk_ = checkpoint_iteration(best_path_);
    } catch (const std::exception& e) {
      throw std::runtime_error(best_path_ + ": cannot be read (" + e.what() +
                               "); restore it, or remove it to let validation choose a new best");
    }
  }
  // Rank 0 reads the checkpoint to resume and sends it to the others (build): only rank
  // 0's machine needs the run folder.
  if (options_.resume) resume_bytes_ = read_file(last_path_);
}

void Trainer::load_data() {
  train_set_ = dataset_of(config_.train, config_.train_split, "data.train", config_.info);
  if (!config_.val.empty())
    val_set_ = dataset_of(config_.val, config_.val_split, "data.val", config_.info);
  if (val_set_) {
    std::set<std::string> trained;
    for (int64_t i = 0; i < train_set_->size(); ++i)
      trained.insert(io::keyframe_name(train_set_->file(i), train_set_->sequence(i)));
    int64_t shared = 0;
    for (int64_t i = 0; i < val_set_->size(); ++i)
      shared += trained.count(io::keyframe_name(val_set_->file(i), val_set_->sequence(i)));
    if (shared > 0)
      spdlog::warn(
          "data.val: {} of its {} keyframes are training keyframes too: the validation "
          "(and the stopping rule) measure fit, not generalisation",
          shared, val_set_->size());
  }
  // Every keyframe's labels within the class list, found now rather than at the step
  // that first draws it (hours in, without the file's name).
  const int64_t K = config_.info.options.num_classes;
  bool any_labelled = false;  // a training pixel that is not void
  for (const auto* set : {train_set_.get(), val_set_.get()})
    for (int64_t i = 0; set && i < set->size(); ++i) {
      const auto& s = set->sequence(i);
      if (s.keyframe_labels.empty())
        throw std::runtime_error(set->file(i) + ": keyframe has no labels (" +
                                 (set == train_set_.get() ? "training" : "validation") +
                                 " needs them)");
      double top = 0;
      cv::minMaxLoc(io::read_labels(s.path(s.keyframe_labels)), nullptr, &top);
      if (top > double(K))
        throw std::runtime_error(s.path(s.keyframe_labels) + " (" + set->file(i) +
                                 "): the keyframe's labels reach " + std::to_string(int(top)) +
                                 ", the class list (data.classes) has " + std::to_string(K) +
                                 " classes: labels 1.." + std::to_string(K) + " (0 = void)");
      any_labelled = any_labelled || (set == train_set_.get() && top > 0);
    }
  if (!any_labelled)
    throw std::runtime_error("data.train: the " + std::to_string(train_set_->size()) +
                             " training keyframes hold no labelled pixel (every label is 0, "
                             "void): nothing to learn from");
  sampler_ = std::make_unique<data::FrameSampler>(*train_set_, config_.sampler);
  if (sampler_->batches_per_epoch() < 1)
    throw std::runtime_error("data: " + std::to_string(train_set_->size()) +
                             " training sequences, fewer than data.sequences_per_batch (" +
                             std::to_string(config_.sampler.sequences_per_batch) + ")");
  if (config_.sampler.sequences_per_batch % world_->size() != 0)
    throw std::runtime_error("data.sequences_per_batch (" +
                             std::to_string(config_.sampler.sequences_per_batch) +
                             ", the global batch) does not split evenly over " +
                             std::to_string(world_->size()) + " processes");
}

// The model and optimiser, fresh (seeded) or from the last checkpoint; then the loader
// at the restored sampler position.
void Trainer::build() {
  const auto& c = config_;
  auto make_optimizer = [&](model::FuseNet& n) -> torch::optim::Optimizer& {
    model::move_to(*n, device_, dtype_);
    if (c.memory_format == "channels_last")
      model::set_memory_format(*n, torch::MemoryFormat::ChannelsLast);
    if (c.optimizer == "adam")
      state_.optimizer = std::make_unique<torch::optim::Adam>(
          n->parameters(), torch::optim::AdamOptions(c.lr).weight_decay(c.weight_decay));
    else
      state_.optimizer = std::make_unique<torch::optim::SGD>(
          n->parameters(),
          torch::optim::SGDOptions(c.lr).momentum(c.momentum).weight_decay(c.weight_decay));
    return *state_.optimizer;
  };
  model::LossOptions loss;
  loss.scale_weights = c.scale_weights;
  loss.keyframe_loss = c.keyframe_loss;
  if (c.class_weights == "median_frequency")
    loss.class_weights = class_weights_of(*train_set_, c.info.options.num_classes).to(device_);
  const fs::path out(out_);
  std::string metrics;
  if (world_->size() > 1) loss.replicas = std::make_shared<WorldReplicas>(world_);
  if (options_.resume) {
    const std::string contents = std::move(resume_bytes_);
    auto loaded = load_training_checkpoint(last_path_, make_optimizer, device_, &contents);
    if (loaded.progress.world_size != world_->size())
      throw std::runtime_error(
          last_path_ + ": written by a run of " + std::to_string(loaded.progress.world_size) +
          " processes; this one has " + std::to_string(world_->size()) +
          ". Resume with the same number (--nproc " + std::to_string(loaded.progress.world_size) +
          " or WORLD_SIZE=" + std::to_string(loaded.progress.world_size) +
          "): each rank's random stream (dropout) cannot be redistributed exactly");
    const std::string differs = config_difference(loaded.progress.config, options_.config_yaml);
    if (!differs.empty())
      throw std::runtime_error(last_path_ + ": the run was configured differently (" + differs +
                               "); only train.iterations may change on --resume");
    state_.net = loaded.net;
    state_.progress = std::move(loaded.progress);
    set_rng_state(state_.progress.rank_rng[size_t(world_->rank())]);
    interval_ = StepStats::unpack(state_.progress.open_interval);
    // A best.pt written after last.pt (the run died between the two, or validates more
    // often than it checkpoints) is not part of the state resumed, and is redone
    // exactly: kept aside.
    if (world_->leader() && best_on_disk_ > state_.progress.iteration) {
      const auto aside = fs::path(best_path_).parent_path() /
                         ("best.iteration" + std::to_string(best_on_disk_) + ".unused.pt");
      fs::rename(best_path_, aside);
      spdlog::warn("{} is from iteration {}, after the resumed checkpoint's {}: moved to {}",
                   best_path_, best_on_disk_, state_.progress.iteration, aside.string());
    }
    for (const auto& h : state_.progress.history) metrics += h + "\n";
    spdlog::info("resuming {} at iteration {} (epoch {}, batch {})", c.output,
                 state_.progress.iteration, state_.progress.epoch, state_.progress.batch);
  } else {
    torch::manual_seed(int64_t(c.seed));
    state_.net = model::FuseNet(c.info.options);
    if (!c.vgg16.empty()) model::load_vgg16(state_.net, c.vgg16);
    if (!c.init.empty()) {
      try {
        const int64_t n = model::init_weights_from(state_.net, c.info, c.init);
        spdlog::info("initialised {} tensors from {} (model.init)", n, c.init);
      } catch (const std::exception& e) {
        throw std::runtime_error(c.init_where + ": " + e.what());
      }
    }
    make_optimizer(state_.net);
  }
  state_.progress.config = options_.config_yaml;
  state_.progress.world_size = world_->size();
  if (world_->leader()) {
    io::write_text_atomically((out / "config.resolved.yaml").string(), options_.config_yaml);
    io::write_text_atomically((out / "metrics.jsonl").string(), metrics);
  }
  if (sync_bn_) state_.net->synchronise_batch_norm(loss.replicas);
  state_.net->freeze_batch_norm(c.batch_norm == "frozen");
  buckets_ = std::make_unique<dist::GradientBuckets>(state_.net->parameters(), world_);
  mvcnet_ = model::MVCNet(state_.net, model::variant(c.info.variant), loss, c.info.occlusion_tol);
  mvcnet_->train();
  loader_ =
      std::make_unique<data::BatchLoader>(*train_set_, *sampler_, c.loader, state_.progress.epoch,
                                          state_.progress.batch, world_->rank(), world_->size());
}

std::string Trainer::last_good_checkpoint() const {
  return fs::exists(last_path_) ? last_path_ : std::string("(none yet)");
}

StepStats Trainer::step(int64_t it) {
  const auto t0 = Clock::now();
  const double lr = learning_rate(config_, it);
  auto& optimizer = *state_.optimizer;
  for (auto& g : optimizer.param_groups()) g.options().set_lr(lr);
  const auto batch = to_device(loader_->next(), device_, dtype_);
  auto result = mvcnet_->forward(batch);
  StepStats s;
  {
    // The step's numbers over all ranks: losses averaged (each rank's is its share of
    // the whole batch's, see model::LossOptions::replicas), pixel counts summed.
    torch::NoGradGuard no_grad;
    const auto& labels = result.labels.back();
    const auto pred = result.predictions.back().argmax(1) + 1;
    const auto valid = labels > 0;
    std::vector<torch::Tensor> parts;
    for (const auto& l : result.scale_losses) parts.push_back(l.detach().reshape({1}));
    parts.push_back(result.loss.detach().reshape({1}));
    parts.push_back((pred.eq(labels) & valid).sum().reshape({1}));
    parts.push_back(valid.sum().reshape({1}));
    auto numbers = torch::cat(parts).to(torch::kCPU, torch::kDouble);
    world_->sum(numbers);
    const auto v = numbers.accessor<double, 1>();
    const size_t n = result.scale_losses.size();
    const double ranks = double(world_->size());
    for (size_t k = 0; k < n; ++k) s.scale_losses.push_back(v[int64_t(k)] / ranks);
    s.loss = v[int64_t(n)] / ranks;
    s.correct = int64_t(v[int64_t(n) + 1]);
    s.labelled = int64_t(v[int64_t(n) + 2]);
  }
  if (!std::all_of(s.scale_losses.begin(), s.scale_losses.end(),
                   [](double v) { return std::isfinite(v); }))
    check_finite_losses(it, s.scale_losses, last_good_checkpoint());  // throws, naming the scale
  optimizer.zero_grad();
  result.loss.backward();
  buckets_->average();
  s.allreduce_seconds = world_->size() > 1 ? buckets_->last_seconds() : 0;
  optimizer.step();
  // A finite loss can still give an overflowing update; such weights never reach a
  // checkpoint.
  for (const auto& p : state_.net->named_parameters())
    if (!torch::isfinite(p.value()).all().item<bool>())
      throw TrainingDiverged("training diverged at iteration " + std::to_string(it) +
                             ": parameter '" + p.key() + "' is not finite after the update (loss " +
                             std::to_string(s.loss) + "); the last good checkpoint is " +
                             last_good_checkpoint() + " (lower train.lr?)");
  if (world_->size() > 1 && !sync_bn_) {
    // Without synchronised batch norm each rank's running statistics follow its own
    // images: rank 0's are the run's (DDP's broadcast_buffers), so that validation,
    // checkpoints and the next step see the same buffers on every rank.
    std::vector<torch::Tensor> buffers;
    for (auto& b : state_.net->buffers()) buffers.push_back(b.data());
    world_->broadcast(buffers);
  }
  s.images = batch.sequences() * (1 + batch.frames()) * world_->size();
  s.steps = 1;
  s.seconds = since(t0);
  state_.progress.elapsed_s += s.seconds;
  state_.progress.iteration = it;
  return s;
}

void Trainer::append_metrics(const std::string& line) {
  state_.progress.history.push_back(line);
  if (!world_->leader()) return;
  const auto path = fs::path(out_) / "metrics.jsonl";
  std::ofstream f(path, std::ios::app);
  f << line << "\n";
  f.close();
  if (!f)
    throw std::runtime_error(path.string() + ": cannot append (disk full or not writable?); " +
                             "the last checkpoint is " + last_good_checkpoint());
}

// One metrics line for the interval since the last log; resets the interval.
void Trainer::log(int64_t it, double lr) {
  const double acc = interval_.labelled ? double(interval_.correct) / interval_.labelled : 0;
  const double mean_loss = interval_.loss / double(interval_.steps);
  const double images_per_s = interval_.images / std::max(interval_.seconds, 1e-9);
  std::vector<double> scales;
  for (double v : interval_.scale_losses) scales.push_back(v / double(interval_.steps));
  append_metrics(
      io::Json::object()
          .set("iteration", it)
          .set("epoch", loader_->epoch())
          .set("loss", mean_loss)
          .set("scale_losses", scales)
          .set("pixel_accuracy", acc)
          .set("lr", lr)
          .set("images_per_s", images_per_s)
          .set("processes", world_->size())
          .set("allreduce_share", interval_.allreduce_seconds / std::max(interval_.seconds, 1e-9))
          .set("allreduce_bytes_per_step", world_->size() > 1 ? buckets_->bytes() : 0)
          .set("elapsed_s", state_.progress.elapsed_s)
          .dump());
  state_.progress.train_curve.insert(state_.progress.train_curve.end(),
                                     {double(it), mean_loss, acc});
  char buf[96];
  std::snprintf(buf, sizeof buf, "loss %.3f, acc %.1f%%, %.1f img/s", mean_loss, 100 * acc,
                images_per_s);
  note_ = buf;
  interval_ = StepStats{};
}

bool Trainer::validate(int64_t it) {
  auto& p = state_.progress;
  auto confusion = validate_keyframes(state_.net, *val_set_, config_.val_limit, kValidationBatch,
                                      device_, world_->rank(), world_->size());
  if (world_->size() > 1) {
    auto counts = torch::tensor(confusion.counts(), torch::kLong);
    world_->sum(counts);
    confusion = eval::ConfusionMatrix(
        confusion.classes(),
        {counts.data_ptr<int64_t>(), counts.data_ptr<int64_t>() + counts.numel()});
  }
  const auto v = confusion.scores();
  const bool best = observe(config_.stopping, p.stopping, it, v.mean_iou);
  append_metrics(io::Json::object()
                     .set("iteration", it)
                     .set("val_pixel_accuracy", v.pixel_accuracy)
                     .set("val_class_accuracy", v.class_accuracy)
                     .set("val_mean_iou", v.mean_iou)
                     .set("best", best)
                     .set("validations_since_improvement", p.stopping.stale)
                     .dump());
  p.val_curve.insert(p.val_curve.end(),
                     {double(it), v.pixel_accuracy, v.class_accuracy, v.mean_iou});
  if (world_->leader())
    spdlog::info("iteration {}: validation pixel acc {:.2f}%, class acc {:.2f}%, mIoU {:.2f}%{}",
                 it, 100 * v.pixel_accuracy, 100 * v.class_accuracy, 100 * v.mean_iou,
                 best ? " (best)" : "");
  if (world_->leader()) write_training_curves(p, (fs::path(out_) / "curves.png").string());
  return best;
}

// best.pt when validation just improved; last.pt every checkpoint_every iterations and
// where this process stops.
void Trainer::checkpoint(int64_t it, bool best, int64_t last_iteration) {
  const bool last = it % config_.checkpoint_every == 0 || it == last_iteration;
  if (!best && !last) return;
  // Every rank: the replicas are checked bit-identical and their generators gathered;
  // rank 0 writes.
  dist::check_replicas_identical(*world_, state_tensors(state_.net),
                                 "checkpoint at iteration " + std::to_string(it));
  state_.progress.rank_rng.clear();
  for (const auto& bytes : world_->all_gather(rng_bytes(rng_state())))
    state_.progress.rank_rng.push_back(rng_tensor(bytes));
  if (!world_->leader()) return;
  auto save = [&](const std::string& path) {
    state_.progress.epoch = loader_->epoch();
    state_.progress.batch = loader_->batch();
    state_.progress.rng = state_.progress.rank_rng.front();
    state_.progress.open_interval = interval_.pack();
    save_training_checkpoint(path, state_.net, config_.info, *state_.optimizer, state_.progress);
  };
  if (best) save(best_path_);
  if (last) save(last_path_);
}

// model.pt from the best validated checkpoint (else the last), curves and summary.json.
void Trainer::export_model() {
  if (!world_->leader()) return;
  const fs::path out(out_);
  const auto& p = state_.progress;
  write_training_curves(p, (out / "curves.png").string());
  const bool validated = p.stopping.best >= 0 && fs::exists(best_path_);
  auto [export_net, info] = model::load_model_checkpoint(validated ? best_path_ : last_path_);
  export_net->eval();
  model::move_to(*export_net, torch::kCPU, torch::kFloat);  // exports are float32 (train.dtype)
  model::save_torchscript(export_net, info, (out / "model.pt").string(),
                          model::InferenceGraph::frozen, "mvcnet-train");
  io::write_text_atomically(
      (out / "summary.json").string(),
      io::Json::object()
              .set("provenance", io::provenance_json())
              .set("name", config_.name)
              .set("variant", config_.info.variant)
              .set("iterations", p.iteration)
              .set("iterations_cap", config_.iterations)
              .set("stop_reason", p.stop_reason)
              .set("early_stop_patience", config_.stopping.patience)
              .set("early_stop_min_delta", config_.stopping.min_delta)
              .set("val_every", config_.val_every)
              // Every step holds sequences_per_batch labelled keyframes (and, in
              // multi-view batches, frames_per_sequence unlabelled views of each).
              .set("labelled_keyframe_presentations",
                   p.iteration * config_.sampler.sequences_per_batch)
              .set("images_seen", p.iteration * config_.sampler.sequences_per_batch *
                                      (1 + config_.sampler.frames_per_sequence))
              .set("epochs", double(p.iteration) / double(sampler_->batches_per_epoch()))
              .set("batch_norm", config_.batch_norm)
              .set("keyframe_loss", config_.keyframe_loss)
              .set("best_val_mean_iou",
                   p.stopping.best >= 0 ? io::Json(p.stopping.best) : io::Json())
              .set("best_iteration", p.stopping.best_iteration)
              .set("model", (out / "model.pt").string())
              .set("exported_from", validated ? "checkpoints/best.pt" : "checkpoints/last.pt")
              .set("training_seconds", p.elapsed_s)
              .dump(2) +
          "\n");
}

TrainResult Trainer::run() {
  const auto& c = config_;
  auto& p = state_.progress;
  const int64_t first = p.iteration + 1;
  const int64_t last = options_.stop_after > 0
                           ? std::min(c.iterations, p.iteration + options_.stop_after)
                           : c.iterations;
  io::Progress progress("training " + c.name, last - p.iteration, "it",
                        options_.progress && world_->leader());
  if (world_->leader())
    spdlog::info("{}: {} {} training sequences{}, {}x{}, width {}, {} iterations on {}{}", c.name,
                 train_set_->size(), c.info.variant,
                 val_set_ ? ", " + std::to_string(val_set_->size()) + " validation" : "",
                 c.info.width, c.info.height, c.info.options.width, c.iterations, device_.str(),
                 world_->size() > 1
                     ? ", " + std::to_string(world_->size()) + " processes (" + world_->backend() +
                           (sync_bn_ ? ", synchronised batch norm)" : ")")
                     : "");
  // A run the stopping rule ended (and that was stopped again before its export) has
  // nothing left to train.
  const bool plateaued = p.stop_reason == to_string(StopReason::kPlateau);
  for (int64_t it = first; it <= last && !plateaued; ++it) {
    const StepStats s = step(it);
    interval_.add(s);
    if (it % c.log_every == 0 || it == c.iterations) log(it, learning_rate(c, it));
    const bool validated = val_set_ && (it % c.val_every == 0 || it == c.iterations);
    const bool best = validated && validate(it);
    const bool stop = validated && exhausted(c.stopping, p.stopping);
    if (stop) {
      p.stop_reason = to_string(StopReason::kPlateau);
      if (interval_.steps > 0) log(it, learning_rate(c, it));
      if (world_->leader())
        spdlog::info(
            "{}: no validation mIoU gain above {:.2f} points in {} validations; stopping "
            "at iteration {} (best {:.2f}% at {})",
            c.name, 100 * c.stopping.min_delta, c.stopping.patience, it, 100 * p.stopping.best,
            p.stopping.best_iteration);
    }
    checkpoint(it, best, stop ? it : last);
    progress.advance(1, note_);
    if (stop) break;
  }
  progress.finish();

  TrainResult r;
  r.iteration = p.iteration;
  r.finished = p.iteration >= c.iterations || p.stop_reason == to_string(StopReason::kPlateau);
  if (r.finished && p.stop_reason.empty())
    p.stop_reason = to_string(c.stopping.patience > 0 ? StopReason::kCap : StopReason::kFixed);
  r.stop_reason = p.stop_reason;
  r.best_miou = p.stopping.best;
  r.best_iteration = p.stopping.best_iteration;
  if (r.finished) export_model();
  world_->finish();
  r.seconds = since(started_);
  return r;
}

TrainResult train(const TrainConfig& config, const TrainOptions& options) {
  return Trainer(config, options).run();
}

}  // namespace mvcnet::train
