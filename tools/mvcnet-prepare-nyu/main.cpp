// NYU Depth v2 downloads -> TUM-layout scenes (docs/tools.md, "mvcnet-prepare-nyu").
#include <spdlog/spdlog.h>

#include <filesystem>

#include "mvcnet/data/nyu/prepare.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool(
      "mvcnet-prepare-nyu",
      "NYU Depth v2 downloads -> frames and keyframe lists for mvcnet-track and training");
  auto& app = tool.app();
  mvcnet::data::nyu::PrepareOptions o;
  std::string classes = "nyu13";
  app.add_option("--labeled", o.labeled, "nyu_depth_v2_labeled.mat (MATLAB v7.3)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--raw", o.raw, "folder with the raw scene folders (bedroom_0001/, ...)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--classes", classes, "label set: nyu13 or nyu40")
      ->check(CLI::IsMember({"nyu13", "nyu40"}));
  app.add_option("--radius", o.radius, "raw frames kept on either side of a labelled frame")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--limit", o.limit, "only the first N labelled frames (-1: all 1449)")
      ->check(CLI::Range(-1, 1000000));
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  o.progress = tool.progress();
  return tool.run([&] {
    namespace io = mvcnet::io;
    o.classes = mvcnet::data::nyu::class_set_from_string(classes);
    const auto lock = io::claim_output_folder(o.out, "--out", "mvcnet-prepare-nyu",
                                              {{o.raw, "--raw"}, {o.labeled, "--labeled"}});
    const auto s = mvcnet::data::nyu::prepare_nyu(o);
    io::write_text_atomically((std::filesystem::path(o.out) / "summary.json").string(),
                              io::Json::object()
                                      .set("tool", "mvcnet-prepare-nyu")
                                      .set("provenance", io::provenance_json())
                                      .set("classes", classes)
                                      .set("radius", o.radius)
                                      .set("keyframes", s.keyframes)
                                      .set("raw_frames", s.raw_frames)
                                      .set("missing_raw_scenes", s.missing_raw_scenes)
                                      .set("scenes", io::Json::object()
                                                         .set("train", s.train_scenes)
                                                         .set("val", s.val_scenes)
                                                         .set("test", s.test_scenes))
                                      .dump(2) +
                                  "\n");
    spdlog::info(
        "wrote {} keyframes and {} raw frames to {} ({} raw scene folders missing); scenes: {} "
        "train, {} val, {} test",
        s.keyframes, s.raw_frames, o.out, s.missing_raw_scenes, s.train_scenes, s.val_scenes,
        s.test_scenes);
    return 0;
  });
}
