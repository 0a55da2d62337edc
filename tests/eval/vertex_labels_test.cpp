// The ScanNet 3D benchmark's scoring of per-vertex labels (eval/vertex_labels.h) on
// hand-computed cases: void truth and classes outside the set ignored, a prediction
// outside the set a miss (never a false positive), the confusion summed over scenes
// before IoU, a class with no true and no predicted vertex without an IoU.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mvcnet/eval/vertex_labels.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

TEST(VertexLabels, TheBenchmarksRulesOnAHandComputedCase) {
  eval::ConfusionMatrix m(4);
  // Scene A: v0 TP1; v1 true 1 predicted 2 (FN1, FP2); v2 TP2; v3 void (its 3 is no FP);
  // v4 true 3 unlabelled (FN3); v5 true 5, outside the set (its 1 is no FP).
  eval::add_vertex_labels(m, {1, 2, 2, 3, 0, 1}, {1, 1, 2, 0, 3, 5}, "A");
  // Scene B: v0 true 2 predicted 7, outside the set: a miss (FN2), not an error; v1 TP3.
  eval::add_vertex_labels(m, {7, 3}, {2, 3}, "B");
  auto s = m.scores();
  ASSERT_EQ(s.ious.size(), 4u);
  EXPECT_DOUBLE_EQ(*s.ious[0], 1.0 / 2);  // TP 1, FN 1
  EXPECT_DOUBLE_EQ(*s.ious[1], 1.0 / 3);  // TP 1, FP 1, FN 1
  EXPECT_DOUBLE_EQ(*s.ious[2], 1.0 / 2);  // TP 1, FN 1
  EXPECT_FALSE(s.ious[3].has_value());    // class 4: no true, no predicted vertex
  EXPECT_DOUBLE_EQ(s.mean_iou, (1.0 / 2 + 1.0 / 3 + 1.0 / 2) / 3);
  // Scene C: a class only predicted scores 0 and joins the mean.
  eval::add_vertex_labels(m, {4}, {1}, "C");
  s = m.scores();
  EXPECT_DOUBLE_EQ(*s.ious[0], 1.0 / 3);  // TP 1, FN 2
  EXPECT_DOUBLE_EQ(*s.ious[3], 0.0);
  EXPECT_DOUBLE_EQ(s.mean_iou, (1.0 / 3 + 1.0 / 3 + 1.0 / 2 + 0.0) / 4);
  EXPECT_THROW(eval::add_vertex_labels(m, {1, 2}, {1}, "D"), std::invalid_argument);
}

TEST(VertexLabels, FilesRoundTripAndBadOnesNameTheLine) {
  const auto dir = fs::temp_directory_path() / "mvcnet_vertex_labels_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "pred");
  fs::create_directories(dir / "gt");
  eval::write_vertex_labels((dir / "gt" / "scene_a.txt").string(), {1, 1, 2, 0, 3, 5});
  eval::write_vertex_labels((dir / "gt" / "scene_b.txt").string(), {2, 3});
  eval::write_vertex_labels((dir / "pred" / "scene_a.txt").string(), {1, 2, 2, 3, 0, 1});
  EXPECT_EQ(eval::read_vertex_labels((dir / "pred" / "scene_a.txt").string()),
            (std::vector<int64_t>{1, 2, 2, 3, 0, 1}));
  try {
    eval::score_vertex_label_folders((dir / "pred").string(), (dir / "gt").string(), 3);
    ADD_FAILURE() << "a scene without predictions was scored";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scene_b.txt: missing"), std::string::npos) << e.what();
  }
  eval::write_vertex_labels((dir / "pred" / "scene_b.txt").string(), {7, 3});
  const auto s =
      eval::score_vertex_label_folders((dir / "pred").string(), (dir / "gt").string(), 3);
  EXPECT_EQ(s.scenes, 2);
  EXPECT_EQ(s.vertices, 8);
  EXPECT_EQ(s.ignored, 2);
  EXPECT_DOUBLE_EQ(s.scores.mean_iou, (1.0 / 2 + 1.0 / 3 + 1.0 / 2) / 3);
  std::ofstream(dir / "pred" / "scene_b.txt") << "2\n3 4\n";
  try {
    eval::read_vertex_labels((dir / "pred" / "scene_b.txt").string());
    ADD_FAILURE() << "a line of two numbers was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scene_b.txt:2:"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcnet::test
