// The map's file formats: PLY written and read back (by our reader and by Open3D), .npy
// files written by us read by numpy.load and written by numpy read by us, and hostile files.
#include <gtest/gtest.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "mvcnet/io/npy.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/palette.h"
#include "mvcnet/io/ply.h"

namespace mvcnet {
namespace {
namespace fs = std::filesystem;

class FormatsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mvcnet_formats_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  void write_bytes(const std::string& name, const std::string& bytes) const {
    std::ofstream(file(name), std::ios::binary) << bytes;
  }
  fs::path dir_;
};

io::LabelledMesh two_triangles() {
  io::LabelledMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5f}};
  m.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0.5f, 0.8f}};
  m.labels = {1, 5, 12, 0};
  m.confidence = {0.25f, 0.5f, 1.0f, 0.0f};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST_F(FormatsTest, PlyRoundTripsAndOpen3DReadsPositionsColoursAndFaces) {
  const auto m = two_triangles();
  io::write_ply(file("m.ply"), m);
  const auto back = io::read_ply(file("m.ply"));
  ASSERT_EQ(back.positions.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.positions[i], m.positions[i]);
    EXPECT_EQ(back.normals[i], m.normals[i]);
    EXPECT_EQ(back.labels[i], m.labels[i]);
    EXPECT_EQ(back.confidence[i], m.confidence[i]);
  }
  ASSERT_EQ(back.triangles.size(), 2u);
  EXPECT_EQ(back.triangles[1], Eigen::Vector3i(0, 2, 3));

  open3d::geometry::TriangleMesh o3d;
  ASSERT_TRUE(open3d::io::ReadTriangleMesh(file("m.ply"), o3d));
  ASSERT_EQ(o3d.vertices_.size(), 4u);
  ASSERT_EQ(o3d.triangles_.size(), 2u);
  ASSERT_EQ(o3d.vertex_colors_.size(), 4u);
  const auto& palette = io::nyu13_palette_rgb();
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR((o3d.vertices_[i] - m.positions[i].cast<double>()).norm(), 0, 1e-7);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(o3d.vertex_colors_[i][k], palette[size_t(m.labels[i])][k] / 255.0, 1e-6);
  }
  EXPECT_EQ(o3d.triangles_[0], Eigen::Vector3i(0, 1, 2));
}

TEST_F(FormatsTest, PointCloudsHaveNoFaceElement) {
  auto m = two_triangles();
  m.triangles.clear();
  m.normals.clear();
  io::write_ply(file("p.ply"), m);
  const auto back = io::read_ply(file("p.ply"));
  EXPECT_EQ(back.positions.size(), 4u);
  EXPECT_TRUE(back.normals.empty());
  EXPECT_TRUE(back.triangles.empty());
  std::ifstream f(file("p.ply"));
  const std::string text((std::istreambuf_iterator<char>(f)), {});
  EXPECT_EQ(text.find("element face"), std::string::npos);
}

TEST_F(FormatsTest, BadPlyFilesGiveErrorsNamingTheFile) {
  io::write_ply(file("good.ply"), two_triangles());
  std::ifstream f(file("good.ply"), std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(f)), {});
  auto expect_error = [&](const std::string& name, const std::string& bytes,
                          const std::string& what) {
    write_bytes(name, bytes);
    try {
      io::read_ply(file(name));
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(file(name)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("truncated.ply", good.substr(0, good.size() - 5), "truncated");
  expect_error("ascii.ply", "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n", "ascii");
  expect_error("noheader.ply", "ply\nformat binary_little_endian 1.0\n", "end_header");
  // A face naming vertex 7 of 4: the last index of the last face.
  std::string bad_index = good;
  const int32_t seven = 7;
  std::memcpy(bad_index.data() + bad_index.size() - 4, &seven, 4);
  expect_error("index.ply", bad_index, "names vertex 7");
  std::string quad = good;
  quad[quad.size() - 13] = 4;  // the second face's count byte
  expect_error("quad.ply", quad, "not a triangle");
  expect_error("huge.ply",
               "ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\nproperty float "
               "x\nproperty float y\nproperty float z\nend_header\n",
               "truncated");
  EXPECT_THROW(io::read_ply(file("absent.ply")), std::runtime_error);
  std::string nan_vertex = good;
  const float nan = std::nanf("");
  std::memcpy(nan_vertex.data() + nan_vertex.find("end_header\n") + 11, &nan, 4);
  expect_error("nan.ply", nan_vertex, "non-finite");
  // Sizes that disagree are refused before anything is written.
  auto m = two_triangles();
  m.labels.pop_back();
  EXPECT_THROW(io::write_ply(file("w.ply"), m), std::invalid_argument);
  m = two_triangles();
  m.triangles.push_back({0, 1, 9});
  EXPECT_THROW(io::write_ply(file("w.ply"), m), std::invalid_argument);
  EXPECT_FALSE(fs::exists(file("w.ply")));
}

TEST_F(FormatsTest, NpyReaderReadsWhatTheWriterWrites) {
  const auto t = torch::arange(24, torch::kFloat).reshape({2, 3, 4}) / 7;
  io::write_npy(file("a.npy"), t);
  const auto back = io::read_npy_floats(file("a.npy"));
  ASSERT_EQ(back.shape, (std::vector<int64_t>{2, 3, 4}));
  for (int64_t i = 0; i < 24; ++i) EXPECT_EQ(back.values[size_t(i)], t.flatten()[i].item<float>());
}

// A Python interpreter that imports numpy: $MVCNET_PYTHON, else /usr/bin/python3, else the
// python3 on PATH (a pyenv or venv one often lacks numpy). Empty when none does.
std::string python_with_numpy() {
  std::vector<std::string> candidates;
  if (const char* p = std::getenv("MVCNET_PYTHON"); p && *p) candidates.push_back(p);
  candidates.push_back("/usr/bin/python3");
  candidates.push_back("python3");
  for (const auto& c : candidates)
    if (std::system(("'" + c + "' -c 'import numpy' > /dev/null 2>&1").c_str()) == 0) return c;
  return "";
}

// The standard output of a command, and its exit status.
std::pair<std::string, int> output_of(const std::string& command) {
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return {"", -1};
  std::string out;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, p)) > 0;) out.append(buffer, n);
  const int status = ::pclose(p);
  return {out, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
}

// The bytes of a float32 tensor in C order (its logical order), as hex.
std::string c_order_hex(const torch::Tensor& t) {
  const auto c = t.to(torch::kFloat).contiguous();
  const auto* bytes = reinterpret_cast<const unsigned char*>(c.data_ptr<float>());
  std::string hex;
  char two[3];
  for (int64_t i = 0; i < c.numel() * 4; ++i) {
    std::snprintf(two, sizeof two, "%02x", bytes[i]);
    hex += two;
  }
  return hex;
}

// Our files read by numpy.load (dtype, shape, order and every value's bits, in C order),
// and numpy's files, header versions 1.0 to 3.0, read by our reader.
TEST_F(FormatsTest, NumpyLoadsOurNpyFilesAndWeReadNumpys) {
  const std::string python = python_with_numpy();
  if (python.empty())
    GTEST_SKIP() << "no Python with numpy ($MVCNET_PYTHON, /usr/bin/python3, python3 on PATH): "
                    "the .npy files are not checked with numpy.load";
  // Class probabilities as mvcnet-fuse writes them ([K,H,W]), a channels-last view of
  // them (non-contiguous: written in logical order), special values, 1-D and 0-D.
  auto probs = torch::rand({13, 5, 7}).softmax(0);
  auto special = torch::tensor({0.0f, -0.0f, 1e-40f, -3.5f, std::numeric_limits<float>::infinity(),
                                -std::numeric_limits<float>::infinity(),
                                std::numeric_limits<float>::quiet_NaN(), 3.4e38f});
  const std::vector<std::pair<std::string, torch::Tensor>> cases = {
      {"probs", probs},
      {"channels_last", probs.unsqueeze(0).contiguous(torch::MemoryFormat::ChannelsLast)[0]},
      {"transposed", probs.transpose(1, 2)},
      {"special", special.reshape({2, 4})},
      {"vector", torch::arange(5, torch::kFloat) / 3},
      {"scalar", torch::tensor(2.5f)},
      {"empty", torch::zeros({0, 3})}};
  std::ofstream script(file("check.py"));
  script << "import sys, numpy\n"
            "for path in sys.argv[1:]:\n"
            "    a = numpy.load(path, allow_pickle=False)\n"
            "    print(a.dtype.str, 'x'.join(map(str, a.shape)) or '-', "
            "int(numpy.isfortran(a) and a.ndim > 1), "
            "numpy.ascontiguousarray(a).tobytes().hex() or '-')\n";
  script.close();
  std::string command = "'" + python + "' " + file("check.py");
  for (const auto& [name, t] : cases) {
    io::write_npy(file(name + ".npy"), t);
    command += " " + file(name + ".npy");
  }
  const auto [out, code] = output_of(command + " 2>&1");
  ASSERT_EQ(code, 0) << out;
  std::istringstream lines(out);
  for (const auto& [name, t] : cases) {
    SCOPED_TRACE(name);
    std::string dtype, shape, fortran, hex;
    ASSERT_TRUE(lines >> dtype >> shape >> fortran >> hex) << out;
    std::string want_shape;
    for (int64_t d = 0; d < t.dim(); ++d) want_shape += (d ? "x" : "") + std::to_string(t.size(d));
    EXPECT_EQ(dtype, "<f4");
    EXPECT_EQ(shape, want_shape.empty() ? "-" : want_shape);
    EXPECT_EQ(fortran, "0");
    const std::string want = c_order_hex(t);
    EXPECT_EQ(hex, want.empty() ? "-" : want);
  }
  // The LibTorch-free writer (mvcnet-map --label-mesh's probabilities): the same bytes
  // through numpy for the same shapes.
  std::string floats_command = "'" + python + "' " + file("check.py");
  for (const auto& [name, t] : cases) {
    const auto c = t.contiguous();
    std::vector<int64_t> shape(c.sizes().begin(), c.sizes().end());
    io::write_npy_floats(file(name + "_floats.npy"), shape,
                         std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel()));
    floats_command += " " + file(name + "_floats.npy");
  }
  const auto [floats_out, floats_code] = output_of(floats_command + " 2>&1");
  ASSERT_EQ(floats_code, 0) << floats_out;
  std::istringstream floats_lines(floats_out);
  for (const auto& [name, t] : cases) {
    SCOPED_TRACE(name + " (write_npy_floats)");
    std::string dtype, shape, fortran, hex;
    ASSERT_TRUE(floats_lines >> dtype >> shape >> fortran >> hex) << floats_out;
    std::string want_shape;
    for (int64_t d = 0; d < t.dim(); ++d) want_shape += (d ? "x" : "") + std::to_string(t.size(d));
    EXPECT_EQ(dtype, "<f4");
    EXPECT_EQ(shape, want_shape.empty() ? "-" : want_shape);
    const std::string want = c_order_hex(t);
    EXPECT_EQ(hex, want.empty() ? "-" : want);
  }
  // The check can fail: a writer that dumped the channels-last tensor's memory (its
  // [H,W,K] order) would not give numpy's bytes.
  EXPECT_NE(c_order_hex(cases[1].second.permute({1, 2, 0})), c_order_hex(cases[1].second));

  // numpy's own files: format versions 1.0, 2.0 and 3.0, and a Fortran-order array,
  // which our reader must refuse.
  std::ofstream writer(file("write.py"));
  writer << "import sys, numpy\n"
            "from numpy.lib import format\n"
            "a = (numpy.arange(2 * 3 * 4, dtype='<f4').reshape(2, 3, 4) - 5) / 7\n"
            "for v in [(1, 0), (2, 0), (3, 0)]:\n"
            "    with open(sys.argv[1] + '/numpy_v%d.npy' % v[0], 'wb') as f:\n"
            "        format.write_array(f, a, version=v)\n"
            "numpy.save(sys.argv[1] + '/numpy_fortran.npy', numpy.asfortranarray(a))\n";
  writer.close();
  const auto [wout, wcode] =
      output_of("'" + python + "' " + file("write.py") + " " + dir_.string() + " 2>&1");
  ASSERT_EQ(wcode, 0) << wout;
  const auto expected = (torch::arange(24, torch::kFloat).reshape({2, 3, 4}) - 5) / 7;
  for (int v = 1; v <= 3; ++v) {
    SCOPED_TRACE("numpy format version " + std::to_string(v));
    const auto back = io::read_npy_floats(file("numpy_v" + std::to_string(v) + ".npy"));
    ASSERT_EQ(back.shape, (std::vector<int64_t>{2, 3, 4}));
    for (int64_t i = 0; i < 24; ++i)
      EXPECT_EQ(back.values[size_t(i)], expected.flatten()[i].item<float>()) << i;
  }
  EXPECT_THROW(io::read_npy_floats(file("numpy_fortran.npy")), std::runtime_error);
}

TEST_F(FormatsTest, BadNpyFilesGiveErrorsNamingTheFile) {
  io::write_npy(file("a.npy"), torch::ones({2, 2}));
  std::ifstream f(file("a.npy"), std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(f)), {});
  auto expect_error = [&](const std::string& name, const std::string& bytes,
                          const std::string& what) {
    write_bytes(name, bytes);
    try {
      io::read_npy_floats(file(name));
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(file(name)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("short.npy", good.substr(0, good.size() - 1), "bytes of data");
  std::string f8 = good;
  f8.replace(f8.find("<f4"), 3, "<f8");
  expect_error("f8.npy", f8, "dtype");
  std::string fortran = good;
  fortran.replace(fortran.find("False"), 5, "True ");
  expect_error("fortran.npy", fortran, "C order");
  expect_error("magic.npy", "not numpy at all", "magic");
  std::string negative = good;
  negative.replace(negative.find("(2, 2)"), 6, "(-2, 2");
  expect_error("negative.npy", negative, "negative");
}

}  // namespace
}  // namespace mvcnet
