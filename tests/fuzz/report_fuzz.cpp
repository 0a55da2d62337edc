// mvcnet-eval's readers of its own outputs and of class lists (issue 29): a class-name
// file, two report.json files compared (--compare), and a fuse folder's summary.json as
// the consistency reads it. Each may refuse (std::runtime_error naming the file); none
// may crash, and a comparison that is accepted must be writable as a table and JSON.
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/compare_reports.h"
#include "mvcnet/eval/view_consistency.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto parts = fuzz::parts_of(data, size, 4);
  try {
    const auto names = eval::class_names_from(fuzz::write_file("report/classes.txt", parts[0]));
    if (names.empty() || names.size() > 255)
      fuzz::finding("a class list of " + std::to_string(names.size()));
  } catch (const std::runtime_error&) {
  }
  try {
    const auto a = fuzz::write_file("report/a.json", parts[1]);
    const auto b = fuzz::write_file("report/b.json", parts[2]);
    const auto methods = eval::summarize_reports({a, b});
    (void)eval::comparison_table(methods);
    (void)eval::comparison_json(methods);
  } catch (const std::runtime_error&) {
  }
  try {
    fuzz::write_file("report/pred/summary.json", parts[3]);
    (void)eval::fused_sequence_files((fuzz::scratch() / "report/pred").string());
  } catch (const std::runtime_error&) {
  }
  return 0;
}
