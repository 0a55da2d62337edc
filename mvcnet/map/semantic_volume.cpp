#include "mvcnet/map/semantic_volume.h"

#include <omp.h>
#include <sys/mman.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "mvcnet/map/semantic_volume_impl.h"
#include "mvcnet/map/vertex_labelling.h"

namespace mvcnet::map {
namespace {

namespace integration = open3d::pipelines::integration;
constexpr int kBlock = SemanticVolume::kBlock;

// The pixels that find a view's blocks are taken every second row and column (and the
// last): neighbouring pixels' rays lie far closer together than a block is wide. Along
// each ray, points a voxel apart through the truncation band.
constexpr int kTouchStride = 2;
// Recently found blocks, by a hash of their key: most samples find one of them again.
constexpr int kRecentSlots = 1024;

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// The memory each part holds: what statistics() reports and predict_statistics()
// foresees. The slabs are counted whole, with the TSDF; the hash map's entries too.
int64_t tsdf_bytes_of(int64_t blocks, int classes) {
  return BlockSlabs::bytes_of(blocks, classes) -
         blocks * int64_t(kBlockVoxels) * classes * int64_t(sizeof(int16_t)) +
         blocks * int64_t(sizeof(std::pair<int64_t, VoxelBlock*>) + 2 * sizeof(void*));
}
int64_t label_bytes_of(int64_t blocks, int classes) {
  return blocks * int64_t(kBlockVoxels) * classes * int64_t(sizeof(int16_t));
}

void check_view(const MapView& view, const std::string& where) {
  const auto& cam = view.camera;
  cam.validate(where);
  if (view.depth.type() != CV_32F || view.depth.cols != cam.width || view.depth.rows != cam.height)
    throw std::invalid_argument(where + ": depth must be float metres of the camera's size " +
                                std::to_string(cam.width) + "x" + std::to_string(cam.height));
  if (!view.T_world_camera.matrix().allFinite())
    throw std::invalid_argument(where + ": the camera pose is not finite");
}

// The sorted keys of the blocks within the truncation band of `depth`'s points (0 where
// missing). `where` non-empty: a point too far from the origin for the keys is an error
// naming it; empty: such points are skipped (the forecast leaves them to integrate).
std::vector<int64_t> touched_blocks(const cv::Mat& depth, const geometry::Pinhole& cam,
                                    const Eigen::Isometry3d& T, const VolumeOptions& o,
                                    const std::string& where) {
  const int W = depth.cols, H = depth.rows;
  const double trunc = o.truncation, block_size = o.voxel_size * kBlock;
  const int steps = int(std::ceil(2 * trunc / o.voxel_size));
  auto sampled = [](int i, int n) { return i % kTouchStride == 0 || i == n - 1; };
  std::vector<int> rows;
  for (int v = 0; v < H; ++v)
    if (sampled(v, H)) rows.push_back(v);
  std::vector<std::vector<int64_t>> found(static_cast<size_t>(omp_get_max_threads()));
  double too_far = 0;
#pragma omp parallel
  {
    std::vector<int64_t>& mine = found[size_t(omp_get_thread_num())];
    std::vector<int64_t> recent(kRecentSlots, -1);
    const Eigen::Matrix3d R = T.linear() / block_size;
    const Eigen::Vector3d t = T.translation() / block_size;
#pragma omp for schedule(static) reduction(max : too_far)
    for (size_t r = 0; r < rows.size(); ++r) {
      const int v = rows[r];
      const float* row = depth.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        if (!sampled(u, W) || row[u] <= 0) continue;
        const float d = row[u];
        const Eigen::Vector3d ray =
            R * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        for (int k = 0; k <= steps; ++k) {
          const double z = d - trunc + 2 * trunc * k / steps;
          if (z <= 0) continue;
          const Eigen::Array3d b = (ray * z + t).array().floor();
          int64_t key;
          if (!(b.abs() < double(kBlockKeyBias - 1)).all() ||
              !SemanticVolume::Impl::key_of(b.cast<int>(), key)) {
            too_far = std::max(too_far, ((ray * z + t) * block_size).norm());
            continue;
          }
          int64_t& slot = recent[size_t((uint64_t(key) * 0x9E3779B97F4A7C15ull) >> 54)];
          if (slot == key) continue;
          slot = key;
          mine.push_back(key);
        }
      }
    }
    std::sort(mine.begin(), mine.end());
    mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
  }
  if (too_far > 0 && !where.empty())
    throw std::invalid_argument(where + ": a point lies too far from the origin (" +
                                std::to_string(too_far) + " m) for the map");
  std::vector<int64_t> keys;  // the threads' sorted lists, merged
  for (const auto& f : found) {
    const auto middle = keys.insert(keys.end(), f.begin(), f.end());
    std::inplace_merge(keys.begin(), middle, keys.end());
  }
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

struct BlockPass {
  const cv::Mat& depth;
  const float* ray_length;
  const int16_t* log_p;      // [pixel][log_p_stride], nullptr: depth only
  const int64_t* log_p_row;  // per depth pixel: the offset of its probabilities' row
  Eigen::Isometry3d T_cw;
  double voxel_size;
  float trunc, fx, fy, cx, cy;
  int W, H;
  int K;
  bool tsdf;  // false: the labels alone (SemanticVolume::integrate_labels)
};

// A voxel's K quantised log-posteriors l (relative to its best class) take a view's lp:
// l + lp, less the new best, clamped to QuantisedLog::kMin.
template <int KC>
inline void add_log_probabilities(int16_t* l, const int16_t* lp, int K) {
#if defined(__SSE2__)
  if constexpr (KC > 8 && KC <= 16) {
    // Sixteen lanes; lp's rows are padded to 16 with kMin, l's tail is copied in and out.
    // Saturating arithmetic gives the scalar path's numbers: the new best is exact (the
    // old best class holds 0), and l + (lp - best) saturates where the scalar one clamps.
    alignas(16) int16_t tail[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::memcpy(tail, l + 8, sizeof(int16_t) * (KC - 8));
    const __m128i l0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(l));
    const __m128i l1 = _mm_load_si128(reinterpret_cast<const __m128i*>(tail));
    const __m128i p0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lp));
    const __m128i p1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lp + 8));
    __m128i m = _mm_max_epi16(_mm_adds_epi16(l0, p0), _mm_adds_epi16(l1, p1));
    m = _mm_max_epi16(m, _mm_shuffle_epi32(m, _MM_SHUFFLE(1, 0, 3, 2)));
    m = _mm_max_epi16(m, _mm_shuffle_epi32(m, _MM_SHUFFLE(2, 3, 0, 1)));
    m = _mm_max_epi16(m, _mm_shufflelo_epi16(m, _MM_SHUFFLE(2, 3, 0, 1)));
    const __m128i best = _mm_set1_epi16(int16_t(_mm_cvtsi128_si32(m)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(l), _mm_adds_epi16(l0, _mm_subs_epi16(p0, best)));
    _mm_store_si128(reinterpret_cast<__m128i*>(tail), _mm_adds_epi16(l1, _mm_subs_epi16(p1, best)));
    std::memcpy(l + 8, tail, sizeof(int16_t) * (KC - 8));
    return;
  }
#endif
  const int n = KC > 0 ? KC : K;
  int32_t best = INT32_MIN;
  for (int k = 0; k < n; ++k) best = std::max(best, int32_t(l[k]) + lp[k]);
  for (int k = 0; k < n; ++k)
    l[k] = int16_t(std::max(int32_t(l[k]) + lp[k] - best, QuantisedLog::kMin));
}

// Each voxel of the blocks in front of (or within the truncation behind) the depth its
// centre projects onto takes that pixel's truncated distance along the ray (Open3D's
// legacy integration); within the band of it, the pixel's log-probabilities, once.
template <int KC>
void integrate_blocks(const std::vector<VoxelBlock*>& work, const BlockPass& p) {
  const int K = KC > 0 ? KC : p.K;
  const Eigen::Matrix3f step = (p.T_cw.linear() * p.voxel_size).cast<float>();
  const float inv_trunc = 1 / p.trunc;
#pragma omp parallel for schedule(dynamic, 4)
  for (size_t b = 0; b < work.size(); ++b) {
    VoxelBlock& block = *work[b];
    const Eigen::Vector3f q0 =
        (p.T_cw * (((block.index * kBlock).cast<double>().array() + 0.5) * p.voxel_size).matrix())
            .cast<float>();
    for (int zy = 0; zy < kBlock * kBlock; ++zy) {
      const int y = zy % kBlock, z = zy / kBlock;
      Eigen::Vector3f q = q0 + step.col(1) * float(y) + step.col(2) * float(z);
      for (int x = 0; x < kBlock; ++x, q += step.col(0)) {
        const int i = zy * kBlock + x;
        if (q.z() <= 0) continue;
        // The nearest pixel (rounding half up; both are >= -0.5 once in the image).
        const float inv_z = 1 / q.z();
        const float fu = p.fx * q.x() * inv_z + p.cx + 0.5f,
                    fv = p.fy * q.y() * inv_z + p.cy + 0.5f;
        if (!(fu >= 0 && fv >= 0 && fu < float(p.W) && fv < float(p.H))) continue;
        const int u = int(fu), v = int(fv);
        const float d = p.depth.ptr<float>(v)[u];
        if (d <= 0) continue;
        const float along_axis = d - q.z();
        const float sdf = along_axis * p.ray_length[size_t(v) * size_t(p.W) + size_t(u)];
        if (p.tsdf && sdf > -p.trunc) {
          const float tsdf = std::min(1.0f, sdf * inv_trunc), w = block.weight[i];
          block.tsdf[i] = (block.tsdf[i] * w + tsdf) / (w + 1);
          block.weight[i] = w + 1;
        }
        if (!p.log_p || std::abs(along_axis) > p.trunc) continue;
        add_log_probabilities<KC>(block.labels + size_t(i) * size_t(K),
                                  p.log_p + p.log_p_row[size_t(v) * size_t(p.W) + size_t(u)], K);
        if (block.count[i] < UINT16_MAX) ++block.count[i];
      }
    }
  }
}

}  // namespace

const VoxelBlock* SemanticVolume::Impl::find(const Eigen::Vector3i& voxel, int& local) const {
  Eigen::Vector3i b;
  for (int k = 0; k < 3; ++k) b[k] = int(floor_div(voxel[k], kBlock));
  int64_t key;
  if (!key_of(b, key)) return nullptr;
  const auto it = blocks.find(key);
  if (it == blocks.end()) return nullptr;
  const Eigen::Vector3i l = voxel - b * kBlock;
  local = (l[2] * kBlock + l[1]) * kBlock + l[0];
  return it->second;
}

std::vector<int64_t> SemanticVolume::Impl::sorted_keys() const {
  std::vector<int64_t> keys;
  keys.reserve(blocks.size());
  for (const auto& [key, b] : blocks) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  return keys;
}

int64_t BlockSlabs::slab_blocks(int classes) {
  const size_t block =
      sizeof(VoxelBlock) + size_t(kBlockVoxels) * size_t(classes) * sizeof(int16_t);
  return std::max<int64_t>(1, int64_t(kSlabBytes / block));
}

int64_t BlockSlabs::bytes_of(int64_t blocks, int classes) {
  const int64_t n = slab_blocks(classes);
  const size_t block =
      sizeof(VoxelBlock) + size_t(kBlockVoxels) * size_t(classes) * sizeof(int16_t);
  const int64_t slab = int64_t(std::max(kSlabBytes, block));
  return (blocks + n - 1) / n * slab;
}

namespace {
size_t slab_length(int classes) { return size_t(BlockSlabs::bytes_of(1, classes)); }
}  // namespace

VoxelBlock* BlockSlabs::allocate() {
  const int64_t n = slab_blocks(classes_);
  if (slabs_.empty() || used_ == n) {
    // Anonymous pages arrive zero-filled: the blocks need no clearing of their own.
    const size_t length = slab_length(classes_), huge = size_t(2) << 20;
    // Aligned to 2 MiB, so that the kernel can back the slab with huge pages.
    void* raw =
        mmap(nullptr, length + huge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t start = uintptr_t(raw), aligned = (start + huge - 1) / huge * huge;
    if (aligned > start) munmap(raw, aligned - start);
    if (const size_t tail = start + length + huge - (aligned + length); tail > 0)
      munmap(reinterpret_cast<void*>(aligned + length), tail);
    void* slab = reinterpret_cast<void*>(aligned);
    madvise(slab, length, MADV_HUGEPAGE);  // advice: without it, 4 KiB pages
    slabs_.push_back(slab);
    used_ = 0;
  }
  char* slab = static_cast<char*>(slabs_.back());
  auto* block = reinterpret_cast<VoxelBlock*>(slab + size_t(used_) * sizeof(VoxelBlock));
  block->labels = reinterpret_cast<int16_t*>(slab + size_t(n) * sizeof(VoxelBlock)) +
                  size_t(used_) * kBlockVoxels * size_t(classes_);
  ++used_;
  return block;
}

BlockSlabs::~BlockSlabs() {
  for (void* slab : slabs_) munmap(slab, slab_length(classes_));
}

cv::Mat depth_in_range(const cv::Mat& depth, const VolumeOptions& o) {
  cv::Mat out = depth.clone();
#pragma omp parallel for schedule(static)
  for (int v = 0; v < out.rows; ++v) {
    float* row = out.ptr<float>(v);
    for (int u = 0; u < out.cols; ++u)
      if (!(row[u] >= o.depth_min && row[u] <= o.depth_max)) row[u] = 0;
  }
  return out;
}

SemanticVolume::SemanticVolume(const VolumeOptions& options, int classes)
    : impl_(std::make_unique<Impl>(options, classes)), options_(options), K_(classes) {
  if (classes < 1) throw std::invalid_argument("SemanticVolume: classes must be positive");
}

SemanticVolume::~SemanticVolume() = default;

Eigen::Vector3i SemanticVolume::voxel_of(const Eigen::Vector3d& p) const {
  const Eigen::Array3d v = (p / options_.voxel_size).array().floor();
  if (!(v.abs() < double(kBlockKeyBias) * kBlock).all())
    throw std::invalid_argument("SemanticVolume::voxel_of: point outside the map's range");
  return v.cast<int>();
}

void SemanticVolume::integrate(const MapView& view, const std::string& where) {
  check_view(view, where);
  if (!view.probabilities || view.rows < 1 || view.cols < 1)
    throw std::invalid_argument(where + ": no class probabilities");
  integrate_view(view, where, true, true);
}

void SemanticVolume::integrate_labels(const MapView& view, const std::string& where) {
  check_view(view, where);
  if (!view.probabilities || view.rows < 1 || view.cols < 1)
    throw std::invalid_argument(where + ": no class probabilities");
  integrate_view(view, where, false, true);
}

void SemanticVolume::integrate_depth(const MapView& view, const std::string& where) {
  check_view(view, where);
  integrate_view(view, where, true, false);
}

void SemanticVolume::integrate_view(const MapView& view, const std::string& where, bool tsdf,
                                    bool labels) {
  const auto& cam = view.camera;
  const int W = int(cam.width), H = int(cam.height);
  const double trunc = options_.truncation, vs = options_.voxel_size;
  const cv::Mat depth = depth_in_range(view.depth, options_);
  Impl& I = *impl_;

  // The view's quantised log-probabilities, pixel by pixel.
  const int64_t P = labels ? view.rows * view.cols : 0;
  // Rows of 16 for the vectorised path (integrate_blocks<13>), padded with the floor.
  const int64_t stride = K_ > 8 && K_ <= 16 ? 16 : K_;
  I.log_p.resize(size_t(P * stride));  // reused: a fresh buffer per view costs page faults
  bool finite = true;
#pragma omp parallel for schedule(static) reduction(&& : finite)
  for (int64_t i = 0; i < P; ++i) {
    int16_t* out = I.log_p.data() + i * stride;
    const float* in = view.probabilities + i;
    for (int64_t k = 0; k < K_; ++k) {
      const float p = in[k * P];
      const bool ok = p >= 0 && p <= 1.0001f;  // false for NaN
      finite = finite && ok;
      out[k] = I.log(ok ? p : 0.f);
    }
    for (int64_t k = K_; k < stride; ++k) out[k] = int16_t(QuantisedLog::kMin);
  }
  if (!finite)
    for (int64_t i = 0; i < P * K_; ++i) {
      const float p = view.probabilities[i];
      if (!(std::isfinite(p) && p >= 0 && p <= 1.0001f))
        throw std::invalid_argument(where + ": a class probability is " + std::to_string(p));
    }
  const std::array<double, 6> cam_key{double(W), double(H), cam.fx, cam.fy, cam.cx, cam.cy};
  if (I.ray_length.empty() || I.ray_camera != cam_key) {
    I.ray_length.resize(size_t(W) * H);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const double x = (u - cam.cx) / cam.fx, y = (v - cam.cy) / cam.fy;
        I.ray_length[size_t(v) * W + u] = float(std::sqrt(x * x + y * y + 1));
      }
    I.ray_camera = cam_key;
  }
  if (labels) {  // a depth pixel takes the probabilities of the pixel covering it
    const double sx = double(view.cols) / W, sy = double(view.rows) / H;
    I.log_p_row.resize(size_t(W) * H);
#pragma omp parallel for schedule(static)
    for (int v = 0; v < H; ++v) {
      const int64_t pr = std::min(int64_t((v + 0.5) * sy), view.rows - 1);
      for (int u = 0; u < W; ++u)
        I.log_p_row[size_t(v) * W + u] =
            (pr * view.cols + std::min(int64_t((u + 0.5) * sx), view.cols - 1)) * stride;
    }
  }
  const Eigen::Isometry3d& T = view.T_world_camera;
  const std::vector<int64_t> touched = touched_blocks(depth, cam, T, options_, where);

  // Nothing about this view can fail now.
  std::vector<VoxelBlock*> work;
  work.reserve(touched.size());
  for (const int64_t key : touched) work.push_back(&I.open(key));

  const Eigen::Isometry3d T_cw = T.inverse();
  const BlockPass pass{depth,
                       I.ray_length.data(),
                       labels ? I.log_p.data() : nullptr,
                       I.log_p_row.data(),
                       T_cw,
                       vs,
                       float(trunc),
                       float(cam.fx),
                       float(cam.fy),
                       float(cam.cx),
                       float(cam.cy),
                       W,
                       H,
                       K_,
                       tsdf};
  // The class count known at compile time for the paper's two label sets.
  if (K_ == 13)
    integrate_blocks<13>(work, pass);
  else if (K_ == 40)
    integrate_blocks<40>(work, pass);
  else
    integrate_blocks<0>(work, pass);
}

VoxelPosterior SemanticVolume::posterior(const Eigen::Vector3i& voxel) const {
  VoxelPosterior out;
  int local = 0;
  const VoxelBlock* b = impl_->find(voxel, local);
  if (!b || b->count[size_t(local)] == 0) return out;
  out.observations = b->count[size_t(local)];
  const int16_t* s = b->labels + size_t(local) * size_t(K_);
  double z = 0;
  for (int k = 0; k < K_; ++k) z += std::exp(s[k] * QuantisedLog::kStep);
  for (int k = 0; k < K_; ++k)
    out.log_probability.push_back(s[k] * QuantisedLog::kStep - std::log(z));
  return out;
}

namespace {

// The labels as vertex_labelling.h reads them.
struct QuantisedVoxels {
  const SemanticVolume::Impl& I;
  int K;
  bool observed(const Eigen::Vector3i& v) const {
    int local = 0;
    const VoxelBlock* b = I.find(v, local);
    return b && b->count[local] > 0;
  }
  void add(const Eigen::Vector3i& v, double w, std::vector<double>& L) const {
    int local = 0;
    const int16_t* s = I.find(v, local)->labels + size_t(local) * size_t(K);
    for (int k = 0; k < K; ++k) L[size_t(k)] += w * s[k] * QuantisedLog::kStep;
  }
};

}  // namespace

void SemanticVolume::label_vertices(io::LabelledMesh& mesh) const {
  map::label_vertices(QuantisedVoxels{*impl_, K_}, options_.voxel_size, K_, mesh);
}

std::vector<float> SemanticVolume::label_any_mesh(io::LabelledMesh& mesh,
                                                  double max_distance) const {
  return map::label_any_mesh(QuantisedVoxels{*impl_, K_}, options_.voxel_size, K_, mesh,
                             max_distance);
}

namespace {

// A box of chunk x chunk x chunk blocks, in voxels: [lo, hi].
struct ChunkBox {
  Eigen::Vector3i lo, hi;
  bool contains(const Eigen::Vector3i& v) const {
    return (v.array() >= lo.array()).all() && (v.array() <= hi.array()).all();
  }
};

// The TSDF of one chunk as an Open3D volume of 8^3-voxel units, for its marching cubes or
// points: the chunk's blocks whole, and of the blocks around them the voxels within
// [lo - before, hi + after] (the others keep weight 0, which Open3D skips). Units are
// filled in key order, so the same blocks give the same result.
std::unique_ptr<integration::ScalableTSDFVolume> open3d_chunk(const SemanticVolume::Impl& I,
                                                              const VolumeOptions& o,
                                                              const ChunkBox& box,
                                                              const std::vector<int64_t>& keys,
                                                              int before, int after) {
  auto volume = std::make_unique<integration::ScalableTSDFVolume>(
      o.voxel_size, o.truncation, integration::TSDFVolumeColorType::NoColor, kBlock);
  const double length = o.voxel_size * kBlock;
  const Eigen::Vector3i lo = box.lo.array() - before, hi = box.hi.array() + after;
  for (const int64_t key : keys) {
    const VoxelBlock& b = *I.blocks.at(key);
    auto unit = std::make_shared<integration::UniformTSDFVolume>(
        length, kBlock, o.truncation, integration::TSDFVolumeColorType::NoColor,
        b.index.cast<double>() * length);
    for (int i = 0; i < kBlockVoxels; ++i) {
      const Eigen::Vector3i l(i % kBlock, (i / kBlock) % kBlock, i / (kBlock * kBlock));
      const Eigen::Vector3i v = b.index * kBlock + l;
      if (!((v.array() >= lo.array()).all() && (v.array() <= hi.array()).all())) continue;
      auto& voxel = unit->voxels_[size_t(unit->IndexOf(l.x(), l.y(), l.z()))];
      voxel.tsdf_ = b.tsdf[i];
      voxel.weight_ = b.weight[i];
    }
    auto& slot = volume->volume_units_[b.index];
    slot.volume_ = std::move(unit);
    slot.index_ = b.index;
  }
  return volume;
}

// Calls visit(box, volume) for each chunk of `chunk`^3 blocks in key order, with the
// blocks within `reach` blocks of it (open3d_chunk's window: before, after voxels). One
// chunk's copy exists at a time: Open3D's voxels take 48 bytes to our 10.
template <typename Visit>
void for_each_chunk(const SemanticVolume::Impl& I, const VolumeOptions& o, int chunk, int before,
                    int after, Visit&& visit) {
  std::map<std::array<int, 3>, std::vector<int64_t>> chunks;
  for (const int64_t key : I.sorted_keys()) {
    const Eigen::Vector3i b = SemanticVolume::Impl::index_of(key);
    chunks[{int(floor_div(b.x(), chunk)), int(floor_div(b.y(), chunk)),
            int(floor_div(b.z(), chunk))}]
        .push_back(key);
  }
  const int reach = before > 0 ? 1 : 0;
  for (const auto& [c, core] : chunks) {
    const Eigen::Vector3i first = Eigen::Vector3i(c[0], c[1], c[2]) * chunk;
    const ChunkBox box{first * kBlock,
                       (first.array() + chunk).matrix() * kBlock - Eigen::Vector3i::Ones()};
    std::vector<int64_t> keys = core;
    for (const int64_t key : core) {
      const Eigen::Vector3i b = SemanticVolume::Impl::index_of(key);
      for (int dz = -reach; dz <= 1; ++dz)
        for (int dy = -reach; dy <= 1; ++dy)
          for (int dx = -reach; dx <= 1; ++dx) {
            const Eigen::Vector3i n = b + Eigen::Vector3i(dx, dy, dz);
            int64_t k;
            if (!SemanticVolume::Impl::key_of(n, k) || !I.blocks.count(k)) continue;
            if ((n.array() >= first.array()).all() && (n.array() < first.array() + chunk).all())
              continue;  // in the chunk already
            keys.push_back(k);
          }
    }
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    visit(box, *open3d_chunk(I, o, box, keys, before, after));
  }
}

struct PositionHash {
  size_t operator()(const std::array<double, 3>& p) const {
    size_t h = 0;
    for (const double x : p) h = h * 1000003u ^ std::hash<double>()(x);
    return h;
  }
};

}  // namespace

// Marching cubes a chunk at a time: a chunk's cubes reach one voxel into the blocks on its
// upper sides, so those get their first voxel layer (no cube based there has all eight
// corners, so none is made twice); vertices on a chunk's faces are made by both chunks at
// the same position and merged by it.
io::LabelledMesh SemanticVolume::extract_mesh(int chunk_blocks) const {
  if (chunk_blocks < 1)
    throw std::invalid_argument("SemanticVolume::extract_mesh: chunk_blocks must be positive");
  open3d::geometry::TriangleMesh merged;
  std::unordered_map<std::array<double, 3>, int, PositionHash> index;
  for_each_chunk(*impl_, options_, chunk_blocks, 0, 1,
                 [&](const ChunkBox&, integration::ScalableTSDFVolume& volume) {
                   const auto part = volume.ExtractTriangleMesh();
                   std::vector<int> to(part->vertices_.size());
                   for (size_t i = 0; i < part->vertices_.size(); ++i) {
                     const auto& p = part->vertices_[i];
                     const auto [it, fresh] = index.emplace(
                         std::array<double, 3>{p.x(), p.y(), p.z()}, int(merged.vertices_.size()));
                     if (fresh) merged.vertices_.push_back(p);
                     to[i] = it->second;
                   }
                   for (const auto& t : part->triangles_)
                     merged.triangles_.emplace_back(to[size_t(t[0])], to[size_t(t[1])],
                                                    to[size_t(t[2])]);
                 });
  merged.ComputeVertexNormals();
  io::LabelledMesh mesh;
  for (const auto& p : merged.vertices_) mesh.positions.push_back(p.cast<float>());
  for (const auto& n : merged.vertex_normals_) mesh.normals.push_back(n.cast<float>());
  for (const auto& t : merged.triangles_) mesh.triangles.push_back(t);
  label_vertices(mesh);
  return mesh;
}

// Points a chunk at a time: each chunk sees two voxel layers of its neighbours on every
// side (Open3D's normals interpolate the TSDF around a point) and keeps the points whose
// lower voxel lies in it.
io::LabelledMesh SemanticVolume::extract_points(int chunk_blocks) const {
  if (chunk_blocks < 1)
    throw std::invalid_argument("SemanticVolume::extract_points: chunk_blocks must be positive");
  io::LabelledMesh cloud;
  const double vs = options_.voxel_size;
  for_each_chunk(*impl_, options_, chunk_blocks, 2, 2,
                 [&](const ChunkBox& box, integration::ScalableTSDFVolume& volume) {
                   const auto part = volume.ExtractPointCloud();
                   for (size_t i = 0; i < part->points_.size(); ++i) {
                     // A point lies between two voxel centres along one axis.
                     const Eigen::Vector3d t =
                         part->points_[i] / vs - Eigen::Vector3d::Constant(0.5);
                     Eigen::Vector3i lower;
                     for (int a = 0; a < 3; ++a)
                       lower[a] = std::abs(t[a] - std::round(t[a])) < 1e-4 ? int(std::round(t[a]))
                                                                           : int(std::floor(t[a]));
                     if (!box.contains(lower)) continue;
                     cloud.positions.push_back(part->points_[i].cast<float>());
                     if (part->HasNormals())
                       cloud.normals.push_back(part->normals_[i].cast<float>());
                   }
                 });
  label_vertices(cloud);
  return cloud;
}

std::vector<int64_t> SemanticVolume::class_voxels() const {
  std::vector<int64_t> counts(size_t(K_), 0);
  for (const auto& [key, b] : impl_->blocks)
    for (int i = 0; i < kBlockVoxels; ++i) {
      if (!b->count[size_t(i)]) continue;
      const int16_t* s = b->labels + size_t(i) * size_t(K_);
      ++counts[size_t(std::max_element(s, s + K_) - s)];
    }
  return counts;
}

VolumeStatistics SemanticVolume::statistics() const {
  VolumeStatistics s;
  s.tsdf_units = s.label_blocks = int64_t(impl_->blocks.size());
  s.tsdf_voxels = s.tsdf_units * kBlockVoxels;
  for (const auto& [key, b] : impl_->blocks)
    for (const uint16_t c : b->count) s.label_voxels += c > 0;
  s.tsdf_bytes = tsdf_bytes_of(s.tsdf_units, K_);
  s.label_bytes = label_bytes_of(s.label_blocks, K_);
  s.allocated_m3 = double(s.label_blocks) * std::pow(options_.voxel_size * kBlock, 3);
  return s;
}

VolumeStatistics SemanticVolume::predict_statistics(const std::vector<MapView>& views,
                                                    const VolumeOptions& o, int classes,
                                                    int64_t stop_above) {
  std::unordered_set<int64_t> blocks;
  auto bytes = [&] {
    return label_bytes_of(int64_t(blocks.size()), classes) +
           tsdf_bytes_of(int64_t(blocks.size()), classes);
  };
  for (const auto& view : views) {
    if (bytes() > stop_above) break;
    const cv::Mat depth = depth_in_range(view.depth, o);
    for (const int64_t key : touched_blocks(depth, view.camera, view.T_world_camera, o, ""))
      blocks.insert(key);
  }
  VolumeStatistics s;
  s.tsdf_units = s.label_blocks = int64_t(blocks.size());
  s.tsdf_voxels = s.tsdf_units * kBlockVoxels;
  s.tsdf_bytes = tsdf_bytes_of(s.tsdf_units, classes);
  s.label_bytes = label_bytes_of(s.label_blocks, classes);
  s.allocated_m3 = double(s.label_blocks) * std::pow(o.voxel_size * kBlock, 3);
  return s;
}

}  // namespace mvcnet::map
