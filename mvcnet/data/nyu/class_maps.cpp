#include "mvcnet/data/nyu/class_maps.h"

#include <sstream>
#include <stdexcept>

namespace mvcnet::data::nyu {
namespace tables {
extern const char* const kNyu894To40To13;
extern const char* const kNyu40To13;
extern const char* const kTrainIndices;
extern const char* const kTestIndices;
}  // namespace tables

namespace {

struct Maps {
  std::vector<uint8_t> to13, to40;
  std::vector<std::string> names13, names40;
};

const Maps& maps() {
  static const Maps m = [] {
    Maps m;
    m.to13.assign(895, 0);
    m.to40.assign(895, 0);
    m.names13.assign(13, "");
    m.names40.assign(40, "");
    std::istringstream in(tables::kNyu894To40To13);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || line.rfind("id894", 0) == 0) continue;
      std::istringstream f(line);
      int id894, id40, id13;
      std::string n894, n40, n13;
      std::getline(f, n894, '\t');
      id894 = std::stoi(n894);
      std::getline(f, n894, '\t');
      f >> id40;
      f.ignore();
      std::getline(f, n40, '\t');
      f >> id13;
      f.ignore();
      std::getline(f, n13);
      if (id894 < 1 || id894 > 894 || id40 < 1 || id40 > 40 || id13 < 1 || id13 > 13)
        throw std::logic_error("nyu class table: bad line '" + line + "'");
      m.to40[id894] = uint8_t(id40);
      m.to13[id894] = uint8_t(id13);
      m.names40[id40 - 1] = n40;
      m.names13[id13 - 1] = n13;
    }
    return m;
  }();
  return m;
}

std::vector<int> read_indices(const char* text) {
  std::istringstream in(text);
  std::vector<int> v;
  int i;
  while (in >> i) v.push_back(i - 1);
  return v;
}

}  // namespace

const std::vector<uint8_t>& label_map(ClassSet set) {
  return set == ClassSet::k13 ? maps().to13 : maps().to40;
}
const std::vector<std::string>& class_names(ClassSet set) {
  return set == ClassSet::k13 ? maps().names13 : maps().names40;
}

cv::Mat remap_labels(const cv::Mat& raw, ClassSet set) {
  if (raw.channels() != 1 || (raw.depth() != CV_16U && raw.depth() != CV_8U))
    throw std::invalid_argument(
        "remap_labels: raw labels must be a single-channel 8- or 16-bit image");
  const auto& lut = label_map(set);
  cv::Mat out(raw.size(), CV_8U);
  for (int v = 0; v < raw.rows; ++v)
    for (int u = 0; u < raw.cols; ++u) {
      const int l = raw.depth() == CV_16U ? raw.at<uint16_t>(v, u) : raw.at<uint8_t>(v, u);
      if (l > 894)
        throw std::invalid_argument("remap_labels: raw label " + std::to_string(l) +
                                    " is not an NYU class (0..894)");
      out.at<uint8_t>(v, u) = lut[l];
    }
  return out;
}

const std::vector<int>& train_indices() {
  static const auto v = read_indices(tables::kTrainIndices);
  return v;
}
const std::vector<int>& test_indices() {
  static const auto v = read_indices(tables::kTestIndices);
  return v;
}

ClassSet class_set_from_string(const std::string& s) {
  if (s == "nyu13") return ClassSet::k13;
  if (s == "nyu40") return ClassSet::k40;
  throw std::invalid_argument("classes must be 'nyu13' or 'nyu40', got '" + s + "'");
}

}  // namespace mvcnet::data::nyu
