#include "mvcnet/data/nyu/nyu_labeled.h"

#include <hdf5.h>

#include <stdexcept>
#include <vector>

namespace mvcnet::data::nyu {
namespace {

struct Dataset {
  hid_t id;
  Dataset(hid_t file, const char* name, const std::string& path)
      : id(H5Dopen2(file, name, H5P_DEFAULT)) {
    if (id < 0)
      throw std::runtime_error(path + ": no dataset '" + name + "' (not the NYU labeled .mat?)");
  }
  ~Dataset() { H5Dclose(id); }
  std::vector<hsize_t> dims() const {
    hid_t space = H5Dget_space(id);
    std::vector<hsize_t> d(H5Sget_simple_extent_ndims(space));
    H5Sget_simple_extent_dims(space, d.data(), nullptr);
    H5Sclose(space);
    return d;
  }
};

// Reads the hyperslab [i, :, ...] of a dataset whose first dimension is the frame.
template <typename T>
std::vector<T> read_frame(const Dataset& ds, hid_t type, int64_t i, const std::string& path,
                          const char* name) {
  auto d = ds.dims();
  std::vector<hsize_t> start(d.size(), 0), count = d;
  start[0] = hsize_t(i);
  count[0] = 1;
  size_t n = 1;
  for (size_t k = 1; k < d.size(); ++k) n *= d[k];
  std::vector<T> out(n);
  hid_t file_space = H5Dget_space(ds.id);
  H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  hid_t mem_space = H5Screate_simple(int(count.size()), count.data(), nullptr);
  const herr_t status = H5Dread(ds.id, type, mem_space, file_space, H5P_DEFAULT, out.data());
  H5Sclose(mem_space);
  H5Sclose(file_space);
  if (status < 0)
    throw std::runtime_error(path + ": cannot read frame " + std::to_string(i) + " of '" + name +
                             "'");
  return out;
}

}  // namespace

LabeledFile::LabeledFile(const std::string& path) : path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become exceptions here, not stderr noise
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw std::runtime_error(path + ": not an HDF5 file (the labeled set is MATLAB v7.3 = HDF5)");
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file_ < 0) throw std::runtime_error(path + ": cannot open");
  const Dataset images(file_, "images", path);
  const auto d = images.dims();
  if (d.size() != 4 || d[1] != 3)
    throw std::runtime_error(path + ": 'images' must be [N][3][W][H]");
  count_ = int64_t(d[0]);
  width_ = int(d[2]);
  height_ = int(d[3]);
  for (const char* name : {"depths", "labels"}) {
    const Dataset ds(file_, name, path);
    const auto e = ds.dims();
    if (e.size() != 3 || int64_t(e[0]) != count_ || int(e[1]) != width_ || int(e[2]) != height_)
      throw std::runtime_error(path + ": '" + name + "' must be [N][W][H] like 'images'");
  }
}

LabeledFile::~LabeledFile() {
  if (file_ >= 0) H5Fclose(file_);
}

std::string LabeledFile::read_string_cell(const char* name, int64_t i) const {
  const Dataset cells(file_, name, path_);
  const auto d = cells.dims();
  if (d.size() != 2 || int64_t(d[0] * d[1]) != count_)
    throw std::runtime_error(path_ + ": '" + name + "' must hold one entry per frame");
  std::vector<hobj_ref_t> refs(count_);
  if (H5Dread(cells.id, H5T_STD_REF_OBJ, H5S_ALL, H5S_ALL, H5P_DEFAULT, refs.data()) < 0)
    throw std::runtime_error(path_ + ": '" + name + "' is not a cell array of references");
  hid_t target = H5Rdereference2(cells.id, H5P_DEFAULT, H5R_OBJECT, &refs[i]);
  if (target < 0)
    throw std::runtime_error(path_ + ": '" + name + "' entry " + std::to_string(i) +
                             " is a dangling reference");
  hid_t space = H5Dget_space(target);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<uint16_t> chars(size_t(std::max<hssize_t>(n, 0)));
  const herr_t status =
      H5Dread(target, H5T_NATIVE_UINT16, H5S_ALL, H5S_ALL, H5P_DEFAULT, chars.data());
  H5Sclose(space);
  H5Dclose(target);
  if (status < 0)
    throw std::runtime_error(path_ + ": '" + name + "' entry " + std::to_string(i) +
                             " is not a string");
  std::string s;
  for (uint16_t c : chars) s.push_back(char(c));
  return s;
}

LabeledFrame LabeledFile::frame(int64_t i) const {
  if (i < 0 || i >= count_)
    throw std::out_of_range(path_ + ": frame " + std::to_string(i) + " of " +
                            std::to_string(count_));
  const int W = width_, H = height_;
  LabeledFrame f;
  {
    const Dataset ds(file_, "images", path_);
    const auto v = read_frame<uint8_t>(ds, H5T_NATIVE_UINT8, i, path_, "images");  // [3][W][H]
    f.rgb.create(H, W, CV_8UC3);
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y)
        for (int c = 0; c < 3; ++c)
          f.rgb.at<cv::Vec3b>(y, x)[2 - c] = v[(size_t(c) * W + x) * H + y];
  }
  {
    const Dataset ds(file_, "depths", path_);
    const auto v = read_frame<float>(ds, H5T_NATIVE_FLOAT, i, path_, "depths");
    f.depth.create(H, W, CV_32F);
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y) f.depth.at<float>(y, x) = v[size_t(x) * H + y];
  }
  {
    const Dataset ds(file_, "labels", path_);
    const auto v = read_frame<uint16_t>(ds, H5T_NATIVE_UINT16, i, path_, "labels");
    f.labels.create(H, W, CV_16U);
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y) f.labels.at<uint16_t>(y, x) = v[size_t(x) * H + y];
  }
  if (H5Lexists(file_, "rawDepths", H5P_DEFAULT) > 0) {
    const Dataset ds(file_, "rawDepths", path_);
    const auto v = read_frame<float>(ds, H5T_NATIVE_FLOAT, i, path_, "rawDepths");
    f.depth_with_holes.create(H, W, CV_32F);
    for (int x = 0; x < W; ++x)
      for (int y = 0; y < H; ++y) f.depth_with_holes.at<float>(y, x) = v[size_t(x) * H + y];
  }
  f.raw_rgb = read_string_cell("rawRgbFilenames", i);
  f.raw_depth = read_string_cell("rawDepthFilenames", i);
  f.scene = read_string_cell("scenes", i);
  return f;
}

}  // namespace mvcnet::data::nyu
