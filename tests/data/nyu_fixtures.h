// Files in the NYU Depth v2 formats, written by the tests: a labeled .mat (HDF5) in the
// official layout, raw PPM colour and little-endian PGM depth frames.
#pragma once

#include <hdf5.h>

#include <opencv2/core.hpp>

#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace mvcnet::test {

// One frame of a labeled file: BGR colour (CV_8UC3), depth in metres (CV_32F) and raw
// class ids 0..894 (CV_16U), all H x W.
struct LabeledFrameData {
  cv::Mat bgr, depth, labels;
};

// A labeled file in the official layout (MATLAB v7.3: HDF5 with the column-major arrays
// stored transposed, images [N][3][W][H] with channel 0 red) holding `frames`, with the
// cell arrays' texts from cell_text(cell name, frame index).
inline void write_labeled_frames(const std::string& path,
                                 const std::vector<LabeledFrameData>& frames,
                                 const std::function<std::string(const char*, int)>& cell_text) {
  const int N = int(frames.size()), W = frames.at(0).bgr.cols, H = frames.at(0).bgr.rows;
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  auto write = [&](const char* name, hid_t type, std::vector<hsize_t> dims, const void* data) {
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    hid_t ds = H5Dcreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    H5Dclose(ds);
    H5Sclose(space);
  };
  std::vector<uint8_t> images(size_t(N) * 3 * W * H);
  std::vector<float> depths(size_t(N) * W * H);
  std::vector<uint16_t> labels(size_t(N) * W * H);
  for (int n = 0; n < N; ++n)
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y) {
        const auto& fr = frames[size_t(n)];
        for (int c = 0; c < 3; ++c)
          images[((size_t(n) * 3 + c) * W + x) * H + y] = fr.bgr.at<cv::Vec3b>(y, x)[2 - c];
        depths[(size_t(n) * W + x) * H + y] = fr.depth.at<float>(y, x);
        labels[(size_t(n) * W + x) * H + y] = fr.labels.at<uint16_t>(y, x);
      }
  write("images", H5T_NATIVE_UINT8, {hsize_t(N), 3, hsize_t(W), hsize_t(H)}, images.data());
  write("depths", H5T_NATIVE_FLOAT, {hsize_t(N), hsize_t(W), hsize_t(H)}, depths.data());
  write("labels", H5T_NATIVE_UINT16, {hsize_t(N), hsize_t(W), hsize_t(H)}, labels.data());
  H5Gclose(H5Gcreate2(f, "#refs#", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  for (const char* cell : {"rawRgbFilenames", "rawDepthFilenames", "scenes"}) {
    std::vector<hobj_ref_t> refs(N);
    for (int n = 0; n < N; ++n) {
      const std::string text = cell_text(cell, n);
      std::vector<uint16_t> chars(text.begin(), text.end());
      const std::string name = std::string("#refs#/") + cell + std::to_string(n);
      write(name.c_str(), H5T_NATIVE_UINT16, {hsize_t(chars.size()), 1}, chars.data());
      H5Rcreate(&refs[n], f, name.c_str(), H5R_OBJECT, -1);
    }
    write(cell, H5T_STD_REF_OBJ, {1, hsize_t(N)}, refs.data());
  }
  H5Fclose(f);
}

// A labeled file in the official layout, small: N frames of W x H with values from their
// coordinates (colour 10 n + 3 x + y + 50 c for channel c = 0 red, depth 1 + 0.1 x +
// 0.01 y + n, raw class (x H + y + n) mod 895).
inline void write_labeled_file(const std::string& path, int N, int W, int H,
                               const std::function<std::string(const char*, int)>& cell_text) {
  std::vector<LabeledFrameData> frames;
  for (int n = 0; n < N; ++n) {
    LabeledFrameData fr{cv::Mat(H, W, CV_8UC3), cv::Mat(H, W, CV_32F), cv::Mat(H, W, CV_16U)};
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y) {
        for (int c = 0; c < 3; ++c)
          fr.bgr.at<cv::Vec3b>(y, x)[2 - c] = uint8_t(10 * n + 3 * x + y + 50 * c);
        fr.depth.at<float>(y, x) = 1.0f + 0.1f * x + 0.01f * y + n;
        fr.labels.at<uint16_t>(y, x) = uint16_t((x * H + y + n) % 895);
      }
    frames.push_back(fr);
  }
  write_labeled_frames(path, frames, cell_text);
}

// A raw depth dump: P5 header, little-endian samples (as the NYU recorder wrote them).
inline void write_raw_depth(const std::string& path, int W, int H, uint16_t value) {
  std::ofstream f(path, std::ios::binary);
  f << "P5\n" << W << " " << H << "\n65535\n";
  for (int i = 0; i < W * H; ++i) f.put(char(value & 0xff)).put(char(value >> 8));
}

inline void write_raw_color(const std::string& path, int W, int H, unsigned char value) {
  std::ofstream f(path, std::ios::binary);
  f << "P6\n" << W << " " << H << "\n255\n";
  for (int i = 0; i < W * H * 3; ++i) f.put(char(value));
}

}  // namespace mvcnet::test
