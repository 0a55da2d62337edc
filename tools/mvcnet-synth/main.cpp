// The synthetic world (docs/tools.md, "mvcnet-synth").
#include <spdlog/spdlog.h>

#include <filesystem>

#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool("mvcnet-synth",
                         "Procedural indoor RGB-D dataset with labels and true poses (TUM layout)");
  auto& app = tool.app();
  mvcnet::data::synth::DatasetOptions o;
  bool preview = false, clean = false;
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--scenes", o.scenes, "number of scenes (rooms)")->check(CLI::Range(1, 1000000));
  app.add_option("--frames", o.frames, "frames per scene (30 Hz)")->check(CLI::Range(1, 1000000));
  app.add_option("--width", o.width, "image width")->check(CLI::Range(8, 4096));
  app.add_option("--height", o.height, "image height")->check(CLI::Range(8, 4096));
  app.add_option("--seed", o.seed, "random seed: the same seed gives the same bytes")
      ->check([](const std::string& s) -> std::string {
        // CLI11 would wrap -1 to 2^64-1 and clamp 2^70: two seeds giving one world.
        const bool digits = !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
        if (digits && (s.size() < 20 || (s.size() == 20 && s <= "18446744073709551615"))) return "";
        return "must be a whole number from 0 to 18446744073709551615, got '" + s + "'";
      });
  app.add_option("--keyframe-every", o.keyframe_every, "sequence files: a keyframe every K frames")
      ->check(CLI::PositiveNumber);
  app.add_option("--radius", o.radius, "sequence files: frames kept on either side of a keyframe")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--test-fraction", o.test_fraction, "share of scenes in the test split")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--val-fraction", o.val_fraction,
                 "share of scenes in a validation split (from the training scenes)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--sparse-labels", o.sparse_labels,
               "label images for the keyframes only (NYUv2's situation); keyframes.txt lists them");
  app.add_option("--dense-mesh", o.dense_mesh,
                 "which scenes get mesh_dense.ply (the true mesh, vertices every 4 cm, for the "
                 "ScanNet benchmark's scores): test, all or none")
      ->check(CLI::IsMember({"test", "all", "none"}));
  app.add_flag("--clean-depth", clean, "exact depth: no sensor noise, quantisation or holes");
  app.add_option("--rgb-noise", o.sensor.rgb_noise, "colour noise (8-bit levels)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--blur", o.sensor.blur, "blur the colour images slightly");
  app.add_flag("--preview", preview, "also write OUT/preview.png: RGB | depth | labels of scene 0");
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  o.progress = tool.progress();
  if (clean) o.sensor.depth_noise = o.sensor.depth_holes = false;
  return tool.run([&] {
    namespace io = mvcnet::io;
    const auto lock = io::claim_output_folder(o.out, "--out", "mvcnet-synth", {});
    const auto s = mvcnet::data::synth::write_dataset(o);
    spdlog::info(
        "wrote {} frames and {} sequence files of {} scenes to {} in {:.1f} s ({:.1f} frames/s)",
        s.frames, s.sequences, o.scenes, o.out, s.seconds, s.frames / s.seconds);
    if (preview) {
      const std::string p = o.out + "/preview.png";
      mvcnet::data::synth::write_preview(o, 0, 4, p);
      spdlog::info("wrote {}", p);
    }
    // Last: a summary.json means the world is complete.
    io::write_text_atomically(
        (std::filesystem::path(o.out) / "summary.json").string(),
        io::Json::object()
                .set("tool", "mvcnet-synth")
                .set("provenance", io::provenance_json())
                .set("scenes", o.scenes)
                .set("frames_per_scene", o.frames)
                .set("width", o.width)
                .set("height", o.height)
                .set("seed", std::to_string(o.seed))
                .set("sparse_labels", o.sparse_labels)
                .set("dense_mesh", o.dense_mesh)
                .set("frames", s.frames)
                .set("sequences", s.sequences)
                .set("splits",
                     io::Json::object().set("train", s.train).set("val", s.val).set("test", s.test))
                .set("seconds", s.seconds)
                .dump(2) +
            "\n");
    return 0;
  });
}
