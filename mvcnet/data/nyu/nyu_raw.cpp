#include "mvcnet/data/nyu/nyu_raw.h"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace mvcnet::data::nyu {
namespace fs = std::filesystem;

cv::Mat read_raw_depth(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open the raw depth file");
  std::string magic;
  int w = 0, h = 0, maxval = 0;
  f >> magic;
  auto skip_comments = [&] {
    f >> std::ws;
    while (f.peek() == '#') {
      std::string line;
      std::getline(f, line);
      f >> std::ws;
    }
  };
  skip_comments();
  f >> w;
  skip_comments();
  f >> h;
  skip_comments();
  f >> maxval;
  if (!f || magic != "P5" || w <= 0 || h <= 0 || maxval != 65535)
    throw std::runtime_error(path + ": not a 16-bit binary PGM (P5, maxval 65535)");
  f.get();  // the single whitespace after the header
  // The samples must be in the file before anything is allocated for them (a header
  // may claim any size).
  const auto header_end = f.tellg();
  const auto file_size = fs::file_size(path);
  if (header_end < 0 || uint64_t(w) * uint64_t(h) * 2 > file_size - uint64_t(header_end))
    throw std::runtime_error(path + ": truncated (expected " + std::to_string(w) + "x" +
                             std::to_string(h) + " samples)");
  std::vector<unsigned char> bytes(size_t(w) * h * 2);
  if (!f.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size())))
    throw std::runtime_error(path + ": truncated (expected " + std::to_string(w) + "x" +
                             std::to_string(h) + " samples)");
  cv::Mat raw(h, w, CV_16U);
  for (size_t i = 0; i < size_t(w) * h; ++i)
    raw.at<uint16_t>(int(i / w), int(i % w)) = uint16_t(bytes[2 * i] | (bytes[2 * i + 1] << 8));
  return raw;
}

cv::Mat raw_depth_to_metres(const cv::Mat& raw, const Calibration& c) {
  CV_Assert(raw.type() == CV_16U);
  cv::Mat m(raw.size(), CV_32F);
  for (int v = 0; v < raw.rows; ++v)
    for (int u = 0; u < raw.cols; ++u) {
      const double r = raw.at<uint16_t>(v, u);
      const double d = r >= c.depth_param2 ? 0.0 : c.depth_param1 / (c.depth_param2 - r);
      m.at<float>(v, u) = float(std::clamp(d, 0.0, c.max_depth));
    }
  return m;
}

cv::Mat register_depth_to_rgb(const cv::Mat& depth, const Calibration& c) {
  CV_Assert(depth.type() == CV_32F);
  const int H = depth.rows, W = depth.cols;
  // Undistorted normalised rays of every depth pixel.
  std::vector<cv::Point2f> pix, rays;
  pix.reserve(size_t(W) * H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) pix.emplace_back(float(u), float(v));
  const cv::Matx33d Kd(c.depth.fx, 0, c.depth.cx, 0, c.depth.fy, c.depth.cy, 0, 0, 1);
  const cv::Matx33d Kc(c.rgb.fx, 0, c.rgb.cx, 0, c.rgb.fy, c.rgb.cy, 0, 0, 1);
  cv::undistortPoints(pix, rays, Kd,
                      cv::Mat(1, 5, CV_64F, const_cast<double*>(c.depth_distortion)));
  std::vector<cv::Point3f> points;
  std::vector<int> source;
  for (size_t i = 0; i < rays.size(); ++i) {
    const float z = depth.at<float>(int(i / W), int(i % W));
    if (!(z > 0)) continue;
    const double X = rays[i].x * z, Y = rays[i].y * z, Z = z;
    const double* R = c.R_rgb_depth;
    points.emplace_back(float(R[0] * X + R[1] * Y + R[2] * Z + c.t_rgb_depth[0]),
                        float(R[3] * X + R[4] * Y + R[5] * Z + c.t_rgb_depth[1]),
                        float(R[6] * X + R[7] * Y + R[8] * Z + c.t_rgb_depth[2]));
  }
  cv::Mat out(int(c.rgb.height), int(c.rgb.width), CV_32F, cv::Scalar(0));
  if (points.empty()) return out;
  std::vector<cv::Point2f> projected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), Kc,
                    cv::Mat(1, 5, CV_64F, const_cast<double*>(c.rgb_distortion)), projected);
  for (size_t i = 0; i < points.size(); ++i) {
    const int u = int(std::lround(projected[i].x)), v = int(std::lround(projected[i].y));
    if (u < 0 || v < 0 || u >= out.cols || v >= out.rows || points[i].z <= 0) continue;
    float& d = out.at<float>(v, u);
    if (d == 0 || points[i].z < d) d = points[i].z;  // nearest surface wins
  }
  return out;
}

double raw_timestamp(const std::string& name) {
  const auto a = name.find('-'), b = name.find('-', a + 1);
  if (a == std::string::npos || b == std::string::npos)
    throw std::runtime_error(name + ": not a raw NYU frame name (x-<timestamp>-<n>.ext)");
  try {
    return std::stod(name.substr(a + 1, b - a - 1));
  } catch (const std::exception&) {
    throw std::runtime_error(name + ": not a raw NYU frame name (x-<timestamp>-<n>.ext)");
  }
}

std::vector<RawFrame> list_raw_frames(const std::string& dir, double max_dt) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": raw scene folder does not exist");
  std::vector<std::pair<double, std::string>> rgb, depth;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("r-", 0) == 0 && e.path().extension() == ".ppm")
      rgb.emplace_back(raw_timestamp(n), n);
    if (n.rfind("d-", 0) == 0 && e.path().extension() == ".pgm")
      depth.emplace_back(raw_timestamp(n), n);
  }
  std::sort(rgb.begin(), rgb.end());
  std::sort(depth.begin(), depth.end());
  std::vector<RawFrame> out;
  for (const auto& [t, n] : rgb) {
    auto it = std::lower_bound(depth.begin(), depth.end(), std::make_pair(t, std::string()));
    const std::pair<double, std::string>* best = nullptr;
    if (it != depth.end()) best = &*it;
    if (it != depth.begin() && (!best || t - std::prev(it)->first < best->first - t))
      best = &*std::prev(it);
    if (best && std::abs(best->first - t) <= max_dt) out.push_back({t, n, best->second});
  }
  return out;
}

}  // namespace mvcnet::data::nyu
