#include "mvcnet/train/trainer.h"

#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#include "mvcnet/data/batch_loader.h"
#include "mvcnet/data/image_tensor.h"
#include "mvcnet/data/splits.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/plot_curves.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/model/mvcnet.h"
#include "mvcnet/model/torchscript_export.h"
#include "mvcnet/model/vgg16_import.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/train/training_checkpoint.h"
#include "mvcnet/train/validation.h"

namespace mvcnet::train {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char* kScaleNames[] = {"1/16", "1/8", "1/4", "1/2", "1/1"};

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
  return median_frequency_weights(pixels, image_pixels);
}

torch::Device device_of(const TrainConfig& c) {
  // Every variant runs a custom op in its loss (label pooling) or forward (warping, view
  // pooling), and those have CPU kernels only so far.
  if (c.device == "cuda")
    throw std::runtime_error(
        "train.device 'cuda': the custom ops (stochastic_label_pool, depth_warp_grid, "
        "warp_bilinear, view_max_pool) have no CUDA kernels yet; train on the CPU "
        "(mvcnet-fuse can run the network on CUDA)");
  return torch::Device(torch::kCPU);
}

data::MultiViewBatch to_device(data::MultiViewBatch b, const torch::Device& dev) {
  for (auto* t : {&b.key_rgb, &b.key_depth, &b.key_labels, &b.key_K, &b.frame_rgb, &b.frame_depth,
                  &b.T_frame_key, &b.frame_K})
    if (t->defined()) *t = t->to(dev);
  return b;
}

void write_curves(const TrainerState& s, const std::string& path) {
  io::Curve loss{"loss", {}}, acc{"train pixel acc", {}}, vpix{"val pixel acc", {}},
      vcls{"val class acc", {}}, viou{"val mIoU", {}};
  for (size_t i = 0; i + 2 < s.train_curve.size(); i += 3) {
    loss.points.emplace_back(s.train_curve[i], s.train_curve[i + 1]);
    acc.points.emplace_back(s.train_curve[i], s.train_curve[i + 2]);
  }
  for (size_t i = 0; i + 3 < s.val_curve.size(); i += 4) {
    vpix.points.emplace_back(s.val_curve[i], s.val_curve[i + 1]);
    vcls.points.emplace_back(s.val_curve[i], s.val_curve[i + 2]);
    viou.points.emplace_back(s.val_curve[i], s.val_curve[i + 3]);
  }
  const cv::Mat img =
      io::plot_panels({{"training loss (deep supervision, sum over scales)", {loss}},
                       {"accuracy", {acc, vpix, vcls, viou}}},
                      "iteration");
  io::write_png(path, img);
}

// The first key (dotted) whose value differs between two resolved configs, ignoring
// train.iterations; empty when they agree.
std::string config_difference(const std::string& a, const std::string& b) {
  std::function<std::string(const YAML::Node&, const YAML::Node&, const std::string&)> diff =
      [&](const YAML::Node& x, const YAML::Node& y, const std::string& path) -> std::string {
    if (path == "train.iterations") return "";
    if (x.IsMap() && y.IsMap()) {
      std::set<std::string> keys;
      for (const auto& kv : x) keys.insert(kv.first.Scalar());
      for (const auto& kv : y) keys.insert(kv.first.Scalar());
      for (const auto& k : keys) {
        const std::string d = diff(x[k], y[k], path.empty() ? k : path + "." + k);
        if (!d.empty()) return d;
      }
      return "";
    }
    YAML::Emitter ex, ey;
    ex << x;
    ey << y;
    return std::string(ex.c_str()) == ey.c_str() ? "" : "key '" + path + "'";
  };
  const YAML::Node x = YAML::Load(a), y = YAML::Load(b);
  return diff(x, y, "");
}

}  // namespace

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

TrainResult train(const TrainConfig& c, const TrainOptions& o) {
  const auto t_start = Clock::now();
  at::set_num_threads(c.threads > 0 ? c.threads
                                    : int(std::max(1u, std::thread::hardware_concurrency())));
  const fs::path out(c.output), ckpt_dir = out / "checkpoints";
  const std::string last_path = (ckpt_dir / "last.pt").string(),
                    best_path = (ckpt_dir / "best.pt").string();
  if (!o.resume && fs::exists(last_path))
    throw std::runtime_error(c.output + ": holds a run already (" + last_path +
                             "); pass --resume to continue it or choose another run.output");
  if (o.resume && !fs::exists(last_path))
    throw std::runtime_error(c.output + ": nothing to resume (no " + last_path + ")");
  fs::create_directories(ckpt_dir);
  const torch::Device device = device_of(c);

  // Data.
  const auto train_files = data::split_sequence_files(c.train, c.train_split);
  if (train_files.empty())
    throw std::runtime_error("data.train: no sequence files found (split '" + c.train_split + "')");
  const data::SequenceDataset train_set(train_files, c.info.width, c.info.height);
  std::unique_ptr<data::SequenceDataset> val_set;
  if (!c.val.empty()) {
    const auto val_files = data::split_sequence_files(c.val, c.val_split);
    if (val_files.empty())
      throw std::runtime_error("data.val: no sequence files found (split '" + c.val_split + "')");
    val_set = std::make_unique<data::SequenceDataset>(val_files, c.info.width, c.info.height);
  }
  for (int64_t i = 0; i < train_set.size(); ++i)
    if (train_set.sequence(i).keyframe_labels.empty())
      throw std::runtime_error(train_set.file(i) +
                               ": keyframe has no labels (training needs them)");
  const data::FrameSampler sampler(train_set, c.sampler);
  if (sampler.batches_per_epoch() < 1)
    throw std::runtime_error("data: " + std::to_string(train_set.size()) +
                             " training sequences, fewer than data.sequences_per_batch (" +
                             std::to_string(c.sampler.sequences_per_batch) + ")");

  // Model, optimiser, state.
  LossOptions loss;
  loss.scale_weights = c.scale_weights;
  if (c.class_weights == "median_frequency")
    loss.class_weights = class_weights_of(train_set, c.info.options.num_classes).to(device);
  TrainerState state;
  model::FuseNet net{nullptr};
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  auto make_optimizer = [&](model::FuseNet& n) -> torch::optim::Optimizer& {
    n->to(device);
    if (c.optimizer == "adam")
      optimizer = std::make_unique<torch::optim::Adam>(
          n->parameters(), torch::optim::AdamOptions(c.lr).weight_decay(c.weight_decay));
    else
      optimizer = std::make_unique<torch::optim::SGD>(
          n->parameters(),
          torch::optim::SGDOptions(c.lr).momentum(c.momentum).weight_decay(c.weight_decay));
    return *optimizer;
  };
  if (o.resume) {
    auto loaded = load_training_checkpoint(last_path, make_optimizer);
    const std::string differs = config_difference(loaded.state.config, o.config_yaml);
    if (!differs.empty())
      throw std::runtime_error(last_path + ": the run was configured differently (" + differs +
                               "); only train.iterations may change on --resume");
    net = loaded.net;
    state = std::move(loaded.state);
    state.config = o.config_yaml;
    io::write_text_atomically((out / "config.resolved.yaml").string(), o.config_yaml);
    set_rng_state(state.rng);
    std::string lines;
    for (const auto& h : state.history) lines += h + "\n";
    io::write_text_atomically((out / "metrics.jsonl").string(), lines);
    spdlog::info("resuming {} at iteration {} (epoch {}, batch {})", c.output, state.iteration,
                 state.epoch, state.batch);
  } else {
    torch::manual_seed(int64_t(c.seed));
    net = model::FuseNet(c.info.options);
    if (!c.vgg16.empty()) model::load_vgg16(net, c.vgg16);
    make_optimizer(net);
    state.config = o.config_yaml;
    io::write_text_atomically((out / "config.resolved.yaml").string(), o.config_yaml);
    io::write_text_atomically((out / "metrics.jsonl").string(), "");
  }
  model::MVCNet mvc(net, model::variant_from_string(c.info.variant), loss, c.info.occlusion_tol);
  mvc->train();

  data::BatchLoader loader(train_set, sampler, c.loader, state.epoch, state.batch);
  std::ofstream metrics(out / "metrics.jsonl", std::ios::app);
  auto log_line = [&](const io::Json& j) {
    const std::string line = j.dump();
    state.history.push_back(line);
    metrics << line << "\n";
    metrics.flush();
  };
  auto checkpoint = [&](const std::string& path) {
    state.epoch = loader.epoch();
    state.batch = loader.batch();
    state.rng = rng_state();
    save_training_checkpoint(path, net, c.info, *optimizer, state);
  };

  auto last_good = [&] { return fs::exists(last_path) ? last_path : std::string("(none yet)"); };
  const int64_t first = state.iteration + 1;
  const int64_t last =
      o.stop_after > 0 ? std::min(c.iterations, state.iteration + o.stop_after) : c.iterations;
  io::Progress progress("training " + c.name, last - state.iteration, "it", o.progress);
  std::string note;  // the progress bar's last metrics
  double sum_loss = 0, interval_s = 0;
  std::vector<double> sum_scales(model::kNumScales, 0);
  int64_t correct = 0, counted = 0, images = 0, steps = 0;
  spdlog::info("{}: {} {} training sequences{}, {}x{}, width {}, {} iterations", c.name,
               train_set.size(), c.info.variant,
               val_set ? ", " + std::to_string(val_set->size()) + " validation" : "", c.info.width,
               c.info.height, c.info.options.width, c.iterations);
  for (int64_t it = first; it <= last; ++it) {
    const auto t0 = Clock::now();
    const double lr = learning_rate(c, it);
    for (auto& g : optimizer->param_groups()) g.options().set_lr(lr);
    const auto batch = to_device(loader.next(), device);
    auto result = mvc->forward(batch);
    std::vector<double> scale_values;
    for (const auto& l : result.scale_losses) scale_values.push_back(l.item<double>());
    if (!std::all_of(scale_values.begin(), scale_values.end(),
                     [](double v) { return std::isfinite(v); }))
      check_finite_losses(it, scale_values, last_good());  // throws, naming the scale
    optimizer->zero_grad();
    result.loss.backward();
    optimizer->step();
    // A finite loss can still give an overflowing update; such weights never reach a
    // checkpoint.
    for (const auto& p : net->named_parameters())
      if (!torch::isfinite(p.value()).all().item<bool>())
        throw TrainingDiverged(
            "training diverged at iteration " + std::to_string(it) + ": parameter '" + p.key() +
            "' is not finite after the update (loss " + std::to_string(result.loss.item<double>()) +
            "); the last good checkpoint is " + last_good() + " (lower train.lr?)");
    {
      torch::NoGradGuard ng;
      const auto& labels = result.labels.back();
      const auto pred = result.predictions.back().argmax(1) + 1;
      const auto valid = labels > 0;
      correct += (pred.eq(labels) & valid).sum().item<int64_t>();
      counted += valid.sum().item<int64_t>();
    }
    sum_loss += result.loss.item<double>();
    for (size_t s = 0; s < scale_values.size(); ++s) sum_scales[s] += scale_values[s];
    images += batch.sequences() * (1 + batch.frames());
    ++steps;
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    interval_s += dt;
    state.elapsed_s += dt;
    state.iteration = it;

    if (it % c.log_every == 0 || it == c.iterations) {
      const double acc = counted ? double(correct) / counted : 0, mean_loss = sum_loss / steps;
      std::vector<double> scales;
      for (double v : sum_scales) scales.push_back(v / steps);
      log_line(io::Json::object()
                   .set("iteration", it)
                   .set("epoch", loader.epoch())
                   .set("loss", mean_loss)
                   .set("scale_losses", scales)
                   .set("pixel_accuracy", acc)
                   .set("lr", lr)
                   .set("images_per_s", images / std::max(interval_s, 1e-9))
                   .set("elapsed_s", state.elapsed_s));
      state.train_curve.insert(state.train_curve.end(), {double(it), mean_loss, acc});
      char buf[96];
      std::snprintf(buf, sizeof buf, "loss %.3f, acc %.1f%%, %.1f img/s", mean_loss, 100 * acc,
                    images / std::max(interval_s, 1e-9));
      note = buf;
      sum_loss = 0, interval_s = 0, correct = counted = images = steps = 0;
      std::fill(sum_scales.begin(), sum_scales.end(), 0);
    }
    if (val_set && (it % c.val_every == 0 || it == c.iterations)) {
      const auto v = validate_keyframes(net, *val_set, c.val_limit, 4, device).scores();
      const bool best = v.mean_iou > state.best_miou;
      if (best) state.best_miou = v.mean_iou, state.best_iteration = it;
      log_line(io::Json::object()
                   .set("iteration", it)
                   .set("val_pixel_accuracy", v.pixel_accuracy)
                   .set("val_class_accuracy", v.class_accuracy)
                   .set("val_mean_iou", v.mean_iou)
                   .set("best", best));
      state.val_curve.insert(state.val_curve.end(),
                             {double(it), v.pixel_accuracy, v.class_accuracy, v.mean_iou});
      spdlog::info("iteration {}: validation pixel acc {:.2f}%, class acc {:.2f}%, mIoU {:.2f}%{}",
                   it, 100 * v.pixel_accuracy, 100 * v.class_accuracy, 100 * v.mean_iou,
                   best ? " (best)" : "");
      if (best) checkpoint(best_path);
      write_curves(state, (out / "curves.png").string());
    }
    if (it % c.checkpoint_every == 0 || it == last) checkpoint(last_path);
    progress.advance(1, note);
  }
  progress.finish();

  TrainResult r;
  r.iteration = state.iteration;
  r.finished = state.iteration >= c.iterations;
  r.best_miou = state.best_miou;
  r.best_iteration = state.best_iteration;
  if (r.finished) {
    write_curves(state, (out / "curves.png").string());
    // The exported model: the best validated one, else the last.
    auto [export_net, info] = load_model_checkpoint(fs::exists(best_path) ? best_path : last_path);
    export_net->eval();
    model::save_torchscript(export_net, info, (out / "model.pt").string());
    io::write_text_atomically(
        (out / "summary.json").string(),
        io::Json::object()
                .set("name", c.name)
                .set("variant", c.info.variant)
                .set("iterations", state.iteration)
                .set("best_val_mean_iou",
                     state.best_miou >= 0 ? io::Json(state.best_miou) : io::Json())
                .set("best_iteration", state.best_iteration)
                .set("model", (out / "model.pt").string())
                .set("exported_from",
                     fs::exists(best_path) ? "checkpoints/best.pt" : "checkpoints/last.pt")
                .set("training_seconds", state.elapsed_s)
                .dump(2) +
            "\n");
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  return r;
}

}  // namespace mvcnet::train
