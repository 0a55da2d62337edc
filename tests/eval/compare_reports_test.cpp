// mvcnet-eval --compare: reports grouped by method, mean ± sample standard deviation
// over a method's runs (seeds), consistency where measured, and the chart.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "mvcnet/eval/compare_reports.h"
#include "mvcnet/io/image_io.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

std::string report(const fs::path& dir, const std::string& name, const std::string& method,
                   double miou, const std::string& extra = "",
                   const std::string& classes = "[\"bed\", \"books\"]") {
  const auto f = dir / (name + ".json");
  std::ofstream(f) << "{\"method\": \"" << method << "\", \"classes\": " << classes
                   << ", \"sets\": {"
                   << "\"single\": {\"pixel_accuracy\": 0.5, \"class_accuracy\": 0.25, "
                   << "\"mean_iou\": " << miou << extra << "}, "
                   << "\"fused\": {\"pixel_accuracy\": 0.75, \"class_accuracy\": 0.5, "
                   << "\"mean_iou\": " << miou + 0.05 << "}}}\n";
  return f.string();
}

// Issue 29: reports over different class sets were averaged into one row.
TEST(CompareReports, ReportsOfOtherClassSetsOrGivenTwiceAreRefused) {
  const auto dir = fs::temp_directory_path() / "mvcnet_compare_classes_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto a = report(dir, "a", "MaxPool", 0.1);
  const auto b = report(dir, "b", "MaxPool", 0.2, "", "[\"bed\", \"books\", \"ceiling\"]");
  const auto c = report(dir, "c", "FuseNet", 0.2, "", "[\"bed\", \"chair\"]");
  for (const auto& [files, needle] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{a, b}, "b.json: its 3 classes are not those of"},
           {{a, c}, "c.json: its 2 classes are not those of"},
           {{a, (dir / "." / "a.json").string()}, "is given twice"}}) {
    try {
      eval::summarize_reports(files);
      ADD_FAILURE() << "accepted " << needle;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(eval::summarize_reports({a, report(dir, "d", "MaxPool", 0.3)})[0].runs, 2);
  fs::remove_all(dir);
}

// Issue 29: --compare's --out, --chart and --json replaced any file (a user's notes,
// a photo). Only its own earlier outputs are recognised as replaceable.
TEST(CompareReports, ItsOwnOutputsAreRecognisedAndAUsersFilesAreNot) {
  const auto dir = fs::temp_directory_path() / "mvcnet_compare_outputs_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto methods = eval::summarize_reports({report(dir, "a", "MaxPool", 0.1)});
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  EXPECT_TRUE(eval::is_comparison_output(
      write("table.md", eval::comparison_table(methods) + eval::kComparisonMark)));
  EXPECT_TRUE(eval::is_comparison_output(write("table.json", eval::comparison_json(methods))));
  io::write_png_with_text((dir / "chart.png").string(), eval::comparison_chart(methods), "Software",
                          "mvcnet-eval --compare");
  EXPECT_TRUE(eval::is_comparison_output((dir / "chart.png").string()));
  EXPECT_FALSE(eval::is_comparison_output(write("notes.md", eval::comparison_table(methods))));
  EXPECT_FALSE(eval::is_comparison_output(write("other.json", "[{\"method\": 1}]")));
  EXPECT_FALSE(eval::is_comparison_output(write("mine.json", "{\"a\": 1}")));
  io::write_png((dir / "photo.png").string(), eval::comparison_chart(methods));
  EXPECT_FALSE(eval::is_comparison_output((dir / "photo.png").string()));
  EXPECT_FALSE(eval::is_comparison_output((dir / "none.md").string()));
  // A score outside [0, 1] is refused, naming it.
  try {
    eval::summarize_reports({report(dir, "b", "MaxPool", 5)});
    ADD_FAILURE() << "accepted a mean IoU of 5";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("score 'mean_iou' is 5"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(CompareReports, MethodsAreGroupedWithMeanAndSampleStandardDeviation) {
  const auto dir = fs::temp_directory_path() / "mvcnet_compare_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<std::string> files{report(dir, "a0", "MaxPool", 0.1, ", \"consistency\": 0.8"),
                                       report(dir, "b0", "FuseNet", 0.45),
                                       report(dir, "a1", "MaxPool", 0.2, ", \"consistency\": 0.9"),
                                       report(dir, "a2", "MaxPool", 0.3, ", \"consistency\": 0.7")};
  const auto methods = eval::summarize_reports(files);
  ASSERT_EQ(methods.size(), 2u);
  EXPECT_EQ(methods[0].method, "MaxPool");  // the order first given
  EXPECT_EQ(methods[0].runs, 3);
  EXPECT_NEAR(methods[0].single.mean_iou.mean, 0.2, 1e-12);
  EXPECT_NEAR(methods[0].single.mean_iou.std, 0.1, 1e-12);  // sqrt((0.01 + 0 + 0.01) / 2)
  EXPECT_NEAR(methods[0].single.consistency.mean, 0.8, 1e-12);
  EXPECT_EQ(methods[0].fused.consistency.n, 0);
  EXPECT_EQ(methods[1].runs, 1);
  const auto table = eval::comparison_table(methods);
  EXPECT_NE(
      table.find("| MaxPool | 3 | 50.00 ± 0.00 | 25.00 ± 0.00 | 20.00 ± 10.00 | 80.00 ± 10.00 "
                 "| 75.00 ± 0.00 | 50.00 ± 0.00 | 25.00 ± 10.00 | - |"),
      std::string::npos)
      << table;
  EXPECT_NE(table.find("| FuseNet | 1 | 50.00 | 25.00 | 45.00 | - | 75.00 | 50.00 | 50.00 | - |"),
            std::string::npos)
      << table;
  // A score only some runs of a method have says over how many it is.
  const auto partial = eval::comparison_table(
      eval::summarize_reports({report(dir, "c0", "Bayes", 0.3, ", \"consistency\": 0.6"),
                               report(dir, "c1", "Bayes", 0.3)}));
  EXPECT_NE(partial.find("| 60.00 (n=1) |"), std::string::npos) << partial;
  // One run per method: no runs column.
  EXPECT_EQ(eval::compare_reports({files[1]}).find("runs"), std::string::npos);
  const auto json = YAML::Load(eval::comparison_json(methods));
  EXPECT_EQ(json[0]["method"].as<std::string>(), "MaxPool");
  EXPECT_NEAR(json[0]["single"]["mean_iou"]["std"].as<double>(), 0.1, 1e-9);
  EXPECT_EQ(json[1]["fused"]["consistency"]["n"].as<int>(), 0);
  const cv::Mat chart = eval::comparison_chart(methods);
  EXPECT_EQ(chart.type(), CV_8UC3);
  EXPECT_EQ(chart.cols, 3 * 360);
  // A broken report is named.
  std::ofstream(dir / "bad.json") << "{\"method\": \"x\"}";
  try {
    eval::summarize_reports({(dir / "bad.json").string()});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: not an mvcnet-eval report"), std::string::npos);
  }
}

}  // namespace
}  // namespace mvcnet::test
