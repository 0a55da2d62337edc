#include "mvcnet/eval/evaluate_predictions.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/data/image_tensor.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/palette.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::eval {
namespace {

namespace fs = std::filesystem;

std::map<std::string, std::string> png_files(const fs::path& dir) {
  std::map<std::string, std::string> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".png")
      files[e.path().stem().string()] = e.path().string();
  return files;
}

// name -> ground-truth label file.
std::map<std::string, std::string> truth_files(const std::string& gt) {
  if (!fs::exists(gt)) throw std::runtime_error(gt + ": ground truth folder does not exist");
  auto pngs = fs::is_directory(gt) ? png_files(gt) : std::map<std::string, std::string>{};
  if (!pngs.empty()) return pngs;
  std::map<std::string, std::string> files;
  for (const auto& f : data::SequenceDataset::find_sequence_files({gt})) {
    const auto s = io::read_sequence(f, /*check_files=*/false);
    if (s.keyframe_labels.empty()) continue;
    const auto [at, fresh] = files.emplace(io::keyframe_name(f, s), s.path(s.keyframe_labels));
    if (!fresh)
      throw std::runtime_error(gt + ": two sequence files hold keyframe '" + at->first + "' (" + f +
                               "); remove the copy");
  }
  if (files.empty())
    throw std::runtime_error(gt + ": holds neither label PNGs nor sequence files with labels");
  return files;
}

}  // namespace

std::vector<std::string> check_fuse_folder(const std::string& folder,
                                           const std::map<std::string, size_t>& counts) {
  const fs::path dir(folder), summary = dir / "summary.json";
  std::string owner;
  if (std::ifstream m(dir / ".mvcnet-output"); m) std::getline(m, owner);
  if (!fs::exists(summary)) {
    if (owner == "mvcnet-fuse")
      throw std::runtime_error(
          folder + ": an unfinished mvcnet-fuse output (no summary.json" +
          (counts.empty() ? std::string()
                          : ", " + std::to_string(counts.begin()->second) + " keyframes so far") +
          "): the run was stopped; fuse again");
    return {};
  }
  const YAML::Node s = config::load_yaml_file(summary);
  if (!s.IsMap() || !s["keyframes"]) return {};  // not mvcnet-fuse's summary
  int64_t keyframes = -1;
  std::vector<std::string> classes;
  try {
    keyframes = s["keyframes"].as<int64_t>();
    if (s["classes"]) classes = s["classes"].as<std::vector<std::string>>();
  } catch (const YAML::Exception&) {
    throw std::runtime_error(summary.string() +
                             ": 'keyframes' must be a count and 'classes' a list of names");
  }
  for (const auto& [name, n] : counts)
    if (int64_t(n) != keyframes)
      throw std::runtime_error(folder + ": " + name + "/ holds " + std::to_string(n) +
                               " predictions, its summary.json counts " +
                               std::to_string(keyframes) +
                               " keyframes: files were added or removed after the run");
  return classes;
}

Evaluation evaluate_predictions(const EvaluateOptions& o) {
  const int64_t K = int64_t(o.class_names.size());
  if (K < 1) throw std::invalid_argument("evaluate_predictions: no class names");
  if (!fs::is_directory(o.pred))
    throw std::runtime_error(o.pred + ": prediction folder does not exist");
  std::vector<std::pair<std::string, std::map<std::string, std::string>>> sets;
  for (const char* name : {"single", "fused"}) {
    auto files = png_files(fs::path(o.pred) / name);
    if (!files.empty()) sets.emplace_back(name, std::move(files));
  }
  if (sets.empty()) {
    auto files = png_files(o.pred);
    if (files.empty())
      throw std::runtime_error(o.pred + ": no label PNGs (in single/, fused/ or the folder)");
    sets.emplace_back(fs::path(o.pred).filename().string(), std::move(files));
  }
  for (size_t i = 1; i < sets.size(); ++i)
    for (const auto& [name, file] : sets[0].second)
      if (!sets[i].second.count(name))
        throw std::runtime_error(o.pred + ": '" + name + "' is in " + sets[0].first +
                                 "/ but not in " + sets[i].first + "/");
  std::map<std::string, size_t> counts;
  for (const auto& [name, files] : sets) counts[name] = files.size();
  const auto fused_classes = check_fuse_folder(o.pred, counts);
  if (!fused_classes.empty() && fused_classes != o.class_names)
    throw std::runtime_error(o.pred + ": its model's " + std::to_string(fused_classes.size()) +
                             " classes (" + fused_classes.front() +
                             ", ...; summary.json) are not "
                             "the " +
                             std::to_string(o.class_names.size()) + " of --classes (" +
                             o.class_names.front() + ", ...): give the model's class list");
  const auto truth = truth_files(o.gt);

  Evaluation ev;
  for (const auto& s : sets) ev.sets.push_back({s.first, ConfusionMatrix(K), {}, {}});
  io::Progress progress("evaluating", int64_t(sets[0].second.size()), "images", o.progress);
  for (const auto& [name, first_file] : sets[0].second) {
    const auto t = truth.find(name);
    if (t == truth.end())
      throw std::runtime_error(first_file + ": no ground truth named '" + name + "' in " + o.gt);
    cv::Mat gt = io::read_labels(t->second);
    for (size_t i = 0; i < sets.size(); ++i) {
      const std::string& file = sets[i].second.at(name);
      const cv::Mat pred = io::read_labels(file);
      if (ev.width == 0) ev.width = pred.cols, ev.height = pred.rows;
      if (pred.cols != ev.width || pred.rows != ev.height)
        throw std::runtime_error(file + ": is " + std::to_string(pred.cols) + "x" +
                                 std::to_string(pred.rows) + ", the other predictions " +
                                 std::to_string(ev.width) + "x" + std::to_string(ev.height));
      if (gt.size() != pred.size()) {
        // Only a scale: another aspect ratio is another crop or camera, not this image.
        if (int64_t(gt.cols) * pred.rows != int64_t(gt.rows) * pred.cols)
          throw std::runtime_error(t->second + ": ground truth of " + std::to_string(gt.cols) +
                                   "x" + std::to_string(gt.rows) +
                                   " is another aspect ratio than " + file + " (" +
                                   std::to_string(pred.cols) + "x" + std::to_string(pred.rows) +
                                   "): not the same image");
        gt = data::resize_nearest(gt, pred.cols, pred.rows);  // the data pipeline's rule
        ev.resized_truth = true;
      }
      try {
        ConfusionMatrix image(K);
        image.add(pred, gt);
        ev.sets[i].confusion.add_counts(image);
        ev.sets[i].per_image.push_back(std::move(image));
      } catch (const std::exception& e) {
        throw std::runtime_error(file + " against " + t->second + ": " + e.what());
      }
      if (o.error_maps) {
        const fs::path dir = fs::path(o.out) / "errors" / sets[i].first;
        fs::create_directories(dir);
        io::write_png((dir / (name + ".png")).string(), io::error_map(pred, gt));
      }
    }
    ev.images.push_back(name);
    progress.advance();
  }
  progress.finish();
  for (auto& s : ev.sets) s.scores = s.confusion.scores();
  const fs::path views = fs::path(o.pred) / "views";
  const bool have_views = fs::is_directory(views) && !fs::is_empty(views);
  if (!have_views && !o.sequences.empty())
    throw std::runtime_error(
        o.pred +
        ": --sequences is for the consistency, but there are no "
        "views' predictions (views/; mvcnet-fuse writes them with --views > 0)");
  if (have_views) {
    ConsistencyOptions c;
    c.pred = o.pred;
    c.occlusion_tol = o.occlusion_tol;
    c.progress = o.progress;
    if (o.sequences.empty())
      c.sequence_files = fused_sequence_files(o.pred);
    else
      for (const auto& f : data::SequenceDataset::find_sequence_files(o.sequences)) {
        const auto [it, fresh] = c.sequence_files.emplace(
            io::keyframe_name(f, io::read_sequence(f, /*check_files=*/false)), f);
        if (!fresh)
          throw std::runtime_error(f + " and " + it->second +
                                   " (--sequences) both give the name '" + it->first + "'");
      }
    ev.consistency = multi_view_consistency(c);
  }
  return ev;
}

}  // namespace mvcnet::eval
