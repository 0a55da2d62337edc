#include "mvcnet/map/reference_volume.h"
#include "mvcnet/map/vertex_labelling.h"

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace mvcnet::map {
namespace {

namespace integration = open3d::pipelines::integration;

// Open3D's volume units of 16^3 voxels (its default), and the depth pixels it samples
// to find the units a view touches (every 4th, its default).
constexpr int kUnitResolution = 16;
constexpr int kUnitSamplingStride = 4;
// Our blocks are half as wide as Open3D's units; the pixels that find them are taken
// every second row and column (and the last): neighbouring pixels' rays lie far closer
// together than a block is wide.
constexpr int kTouchStride = 2;
constexpr int kVoxels = SemanticVolume::kBlock * SemanticVolume::kBlock * SemanticVolume::kBlock;
// Block coordinates are packed into one 64-bit key, 21 bits each.
constexpr int64_t kKeyBias = int64_t(1) << 20;

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

struct Block {
  Eigen::Vector3i origin;       // voxel index of its first voxel
  std::vector<float> log_sum;   // [voxel][class]
  std::vector<uint16_t> count;  // views that observed each voxel
};

// The memory each part holds: what statistics() reports and predict_statistics() foresees.
int64_t tsdf_bytes_of(int64_t units) {
  const int64_t unit_voxels = int64_t(kUnitResolution) * kUnitResolution * kUnitResolution;
  return units * int64_t(unit_voxels * sizeof(open3d::geometry::TSDFVoxel) +
                         sizeof(integration::UniformTSDFVolume));
}
int64_t label_bytes_of(int64_t blocks, int classes) {
  return blocks * int64_t(sizeof(Block) + kVoxels * (classes * sizeof(float) + sizeof(uint16_t)));
}

}  // namespace

struct ReferenceVolume::Impl {
  integration::ScalableTSDFVolume tsdf;
  std::unordered_map<int64_t, std::unique_ptr<Block>> blocks;
  std::vector<float> log_p;  // the view being integrated, [pixel][class]
  Impl(const VolumeOptions& o)
      : tsdf(o.voxel_size, o.truncation, integration::TSDFVolumeColorType::NoColor, kUnitResolution,
             kUnitSamplingStride) {}

  static bool key_of(const Eigen::Vector3i& block, int64_t& key) {
    for (int k = 0; k < 3; ++k)
      if (block[k] < -kKeyBias || block[k] >= kKeyBias) return false;
    key = (int64_t(block[0]) + kKeyBias) << 42 | (int64_t(block[1]) + kKeyBias) << 21 |
          (int64_t(block[2]) + kKeyBias);
    return true;
  }
  const Block* find(const Eigen::Vector3i& voxel, int& local) const {
    Eigen::Vector3i b;
    for (int k = 0; k < 3; ++k) b[k] = int(floor_div(voxel[k], kBlock));
    int64_t key;
    if (!key_of(b, key)) return nullptr;
    const auto it = blocks.find(key);
    if (it == blocks.end()) return nullptr;
    const Eigen::Vector3i l = voxel - b * kBlock;
    local = (l[2] * kBlock + l[1]) * kBlock + l[0];
    return it->second.get();
  }
};

ReferenceVolume::ReferenceVolume(const VolumeOptions& options, int classes)
    : impl_(std::make_unique<Impl>(options)), options_(options), K_(classes) {
  if (classes < 1) throw std::invalid_argument("ReferenceVolume: classes must be positive");
}

ReferenceVolume::~ReferenceVolume() = default;

Eigen::Vector3i ReferenceVolume::voxel_of(const Eigen::Vector3d& p) const {
  const Eigen::Array3d v = (p / options_.voxel_size).array().floor();
  if (!(v.abs() < double(kKeyBias) * kBlock).all())
    throw std::invalid_argument("ReferenceVolume::voxel_of: point outside the map's range");
  return v.cast<int>();
}

void ReferenceVolume::integrate(const MapView& view, const std::string& where) {
  const auto& cam = view.camera;
  cam.validate(where);
  if (view.depth.type() != CV_32F || view.depth.cols != cam.width || view.depth.rows != cam.height)
    throw std::invalid_argument(where + ": depth must be float metres of the camera's size " +
                                std::to_string(cam.width) + "x" + std::to_string(cam.height));
  if (!view.probabilities || view.rows < 1 || view.cols < 1)
    throw std::invalid_argument(where + ": no class probabilities");
  if (!view.T_world_camera.matrix().allFinite())
    throw std::invalid_argument(where + ": the camera pose is not finite");
  const int W = int(cam.width), H = int(cam.height);
  const double trunc = options_.truncation, vs = options_.voxel_size;

  const cv::Mat depth = depth_in_range(view.depth, options_);

  // The view's log-probabilities, pixel by pixel.
  const int64_t P = view.rows * view.cols;
  std::vector<float>& log_p = impl_->log_p;  // reused: a fresh buffer per view costs page faults
  log_p.resize(size_t(P * K_));
  const float floor = float(options_.probability_floor);
  bool finite = true;
#pragma omp parallel for schedule(static) reduction(&& : finite)
  for (int64_t i = 0; i < P; ++i) {
    float* out = log_p.data() + i * K_;
    for (int64_t k = 0; k < K_; ++k) {
      const float p = view.probabilities[k * P + i];
      finite = finite && std::isfinite(p) && p >= 0 && p <= 1.0001f;
      out[k] = std::log(std::max(p, floor));
    }
  }
  if (!finite)
    for (int64_t i = 0; i < P * K_; ++i) {
      const float p = view.probabilities[i];
      if (!(std::isfinite(p) && p >= 0 && p <= 1.0001f))
        throw std::invalid_argument(where + ": a class probability is " + std::to_string(p));
    }
  // The blocks within the truncation band of a measured point.
  const Eigen::Isometry3d& T = view.T_world_camera;
  const double block_size = vs * kBlock;
  // Points along each pixel's ray through the band, a voxel apart, find them;
  // neighbouring pixels mostly find the same blocks.
  const int steps = int(std::ceil(2 * trunc / vs));
  std::vector<int64_t> touched;
  int64_t last = -1;
  auto sampled = [](int i, int n) { return i % kTouchStride == 0 || i == n - 1; };
  for (int v = 0; v < H; ++v) {
    if (!sampled(v, H)) continue;
    for (int u = 0; u < W; ++u) {
      if (!sampled(u, W)) continue;
      const float d = depth.at<float>(v, u);
      if (d <= 0) continue;
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      for (int k = 0; k <= steps; ++k) {
        const double z = d - trunc + 2 * trunc * k / steps;
        if (z <= 0) continue;
        const Eigen::Array3d b = ((T * (ray * z)).array() / block_size).floor();
        int64_t key;
        if (!(b.abs() < double(kKeyBias - 1)).all() || !Impl::key_of(b.cast<int>(), key))
          throw std::invalid_argument(where + ": a point lies too far from the origin (" +
                                      std::to_string((T * (ray * z)).norm()) + " m) for the map");
        if (key != last) touched.push_back(key), last = key;
      }
    }
  }
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());

  // The geometry, now that nothing about this view can fail.
  {
    open3d::geometry::Image o3d_depth, o3d_color;
    o3d_depth.Prepare(W, H, 1, 4);
    for (int v = 0; v < H; ++v)
      std::memcpy(o3d_depth.data_.data() + size_t(v) * W * 4, depth.ptr<float>(v), size_t(W) * 4);
    o3d_color.Prepare(W, H, 1, 4);  // unused: the TSDF has no colour
    const open3d::geometry::RGBDImage rgbd(o3d_color, o3d_depth);
    const open3d::camera::PinholeCameraIntrinsic intrinsic(W, H, cam.fx, cam.fy, cam.cx, cam.cy);
    impl_->tsdf.Integrate(rgbd, intrinsic, view.T_world_camera.inverse().matrix());
  }

  std::vector<Block*> work;
  for (const int64_t key : touched) {
    auto& slot = impl_->blocks[key];
    if (!slot) {
      slot = std::make_unique<Block>();
      slot->origin =
          Eigen::Vector3i(int((key >> 42) - kKeyBias), int(((key >> 21) & 0x1fffff) - kKeyBias),
                          int((key & 0x1fffff) - kKeyBias)) *
          kBlock;
      slot->log_sum.assign(size_t(kVoxels * K_), 0.f);
      slot->count.assign(kVoxels, 0);
    }
    work.push_back(slot.get());
  }

  // Each voxel of those blocks within the band of the depth its centre projects onto
  // adds that pixel's log-probabilities, once.
  const Eigen::Isometry3d T_cw = T.inverse();
  const double sx = double(view.cols) / W, sy = double(view.rows) / H;
  const Eigen::Matrix3d step = T_cw.linear() * vs;  // a voxel along x, y, z, in the camera
#pragma omp parallel for schedule(dynamic, 4)
  for (size_t b = 0; b < work.size(); ++b) {
    Block& block = *work[b];
    const Eigen::Vector3d q0 = T_cw * ((block.origin.cast<double>().array() + 0.5) * vs).matrix();
    for (int i = 0; i < kVoxels; ++i) {
      const int x = i % kBlock, y = (i / kBlock) % kBlock, z = i / (kBlock * kBlock);
      const Eigen::Vector3d q = q0 + step.col(0) * x + step.col(1) * y + step.col(2) * z;
      if (q.z() <= 0) continue;
      // The nearest pixel (rounding half up; both are >= -0.5 once in the image).
      const double inv_z = 1 / q.z();
      const double fu = cam.fx * q.x() * inv_z + cam.cx + 0.5,
                   fv = cam.fy * q.y() * inv_z + cam.cy + 0.5;
      if (!(fu >= 0 && fv >= 0 && fu < W && fv < H)) continue;
      const int u = int(fu), v = int(fv);
      const float d = depth.at<float>(v, u);
      if (d <= 0 || std::abs(d - q.z()) > trunc) continue;
      const long pr = std::min(long((v + 0.5) * sy), long(view.rows - 1));
      const long pc = std::min(long((u + 0.5) * sx), long(view.cols - 1));
      const float* lp = log_p.data() + (pr * view.cols + pc) * K_;
      float* sum = block.log_sum.data() + size_t(i) * K_;
      for (int k = 0; k < K_; ++k) sum[k] += lp[k];
      if (block.count[size_t(i)] < UINT16_MAX) ++block.count[size_t(i)];
    }
  }
}

void ReferenceVolume::integrate_depth(const MapView& view, const std::string& where) {
  const auto& cam = view.camera;
  cam.validate(where);
  if (view.depth.type() != CV_32F || view.depth.cols != cam.width || view.depth.rows != cam.height)
    throw std::invalid_argument(where + ": depth must be float metres of the camera's size " +
                                std::to_string(cam.width) + "x" + std::to_string(cam.height));
  if (!view.T_world_camera.matrix().allFinite())
    throw std::invalid_argument(where + ": the camera pose is not finite");
  const int W = int(cam.width), H = int(cam.height);
  const cv::Mat depth = depth_in_range(view.depth, options_);
  open3d::geometry::Image o3d_depth, o3d_color;
  o3d_depth.Prepare(W, H, 1, 4);
  for (int v = 0; v < H; ++v)
    std::memcpy(o3d_depth.data_.data() + size_t(v) * W * 4, depth.ptr<float>(v), size_t(W) * 4);
  o3d_color.Prepare(W, H, 1, 4);
  const open3d::geometry::RGBDImage rgbd(o3d_color, o3d_depth);
  const open3d::camera::PinholeCameraIntrinsic intrinsic(W, H, cam.fx, cam.fy, cam.cx, cam.cy);
  impl_->tsdf.Integrate(rgbd, intrinsic, view.T_world_camera.inverse().matrix());
}

VoxelPosterior ReferenceVolume::posterior(const Eigen::Vector3i& voxel) const {
  VoxelPosterior out;
  int local = 0;
  const Block* b = impl_->find(voxel, local);
  if (!b || b->count[size_t(local)] == 0) return out;
  out.observations = b->count[size_t(local)];
  const float* s = b->log_sum.data() + size_t(local) * K_;
  out.log_probability.assign(s, s + K_);
  return out;
}

namespace {

// The float sums as vertex_labelling.h reads them.
struct FloatVoxels {
  const ReferenceVolume::Impl& I;
  int K;
  bool observed(const Eigen::Vector3i& v) const {
    int local = 0;
    const Block* b = I.find(v, local);
    return b && b->count[size_t(local)] > 0;
  }
  void add(const Eigen::Vector3i& v, double w, std::vector<double>& L) const {
    int local = 0;
    const float* s = I.find(v, local)->log_sum.data() + size_t(local) * size_t(K);
    for (int k = 0; k < K; ++k) L[size_t(k)] += w * s[k];
  }
};

}  // namespace

void ReferenceVolume::label_vertices(io::LabelledMesh& mesh) const {
  map::label_vertices(FloatVoxels{*impl_, K_}, options_.voxel_size, K_, mesh);
}

std::vector<float> ReferenceVolume::label_any_mesh(io::LabelledMesh& mesh,
                                                   double max_distance) const {
  return map::label_any_mesh(FloatVoxels{*impl_, K_}, options_.voxel_size, K_, mesh, max_distance);
}

io::LabelledMesh ReferenceVolume::extract_mesh() const {
  auto o3d = impl_->tsdf.ExtractTriangleMesh();
  o3d->ComputeVertexNormals();
  io::LabelledMesh mesh;
  for (const auto& p : o3d->vertices_) mesh.positions.push_back(p.cast<float>());
  for (const auto& n : o3d->vertex_normals_) mesh.normals.push_back(n.cast<float>());
  for (const auto& t : o3d->triangles_) mesh.triangles.push_back(t);
  label_vertices(mesh);
  return mesh;
}

io::LabelledMesh ReferenceVolume::extract_points() const {
  auto o3d = impl_->tsdf.ExtractPointCloud();
  io::LabelledMesh cloud;
  for (const auto& p : o3d->points_) cloud.positions.push_back(p.cast<float>());
  if (o3d->HasNormals())
    for (const auto& n : o3d->normals_) cloud.normals.push_back(n.cast<float>());
  label_vertices(cloud);
  return cloud;
}

std::vector<int64_t> ReferenceVolume::class_voxels() const {
  std::vector<int64_t> counts(size_t(K_), 0);
  for (const auto& [key, b] : impl_->blocks)
    for (int i = 0; i < kVoxels; ++i) {
      if (!b->count[size_t(i)]) continue;
      const float* s = b->log_sum.data() + size_t(i) * K_;
      ++counts[size_t(std::max_element(s, s + K_) - s)];
    }
  return counts;
}

VolumeStatistics ReferenceVolume::statistics() const {
  VolumeStatistics s;
  s.tsdf_units = int64_t(impl_->tsdf.volume_units_.size());
  s.tsdf_voxels = s.tsdf_units * int64_t(kUnitResolution) * kUnitResolution * kUnitResolution;
  s.tsdf_bytes = tsdf_bytes_of(s.tsdf_units);
  s.label_blocks = int64_t(impl_->blocks.size());
  for (const auto& [key, b] : impl_->blocks)
    for (const uint16_t c : b->count) s.label_voxels += c > 0;
  s.label_bytes = label_bytes_of(s.label_blocks, K_);
  s.allocated_m3 = double(s.label_blocks) * std::pow(options_.voxel_size * kBlock, 3);
  return s;
}

}  // namespace mvcnet::map
