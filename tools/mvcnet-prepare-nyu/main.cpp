// mvcnet-prepare-nyu --labeled FILE.mat --raw DIR --out DIR [--classes nyu13|nyu40]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "mvcnet/data/nyu/prepare.h"
#include "mvcnet/io/output_paths.h"

int main(int argc, char** argv) {
  CLI::App app{"NYU Depth v2 downloads -> frames and keyframe lists for mvcnet-track and training"};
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
  app.add_option("--limit", o.limit, "only the first N labelled frames");
  CLI11_PARSE(app, argc, argv);
  try {
    o.classes = mvcnet::data::nyu::class_set_from_string(classes);
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-prepare-nyu",
                                                      {{o.raw, "--raw"}, {o.labeled, "--labeled"}});
    const auto s = mvcnet::data::nyu::prepare_nyu(o);
    spdlog::info("wrote {} keyframes and {} raw frames to {} ({} raw scene folders missing)",
                 s.keyframes, s.raw_frames, o.out, s.missing_raw_scenes);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
