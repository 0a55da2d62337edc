#include "mvcnet/map/map_scores.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace mvcnet::map {
namespace {

// The view's pixel and depth measurement for world point p, if p is in front of it and
// its depth there is within `tolerance` of the measurement.
bool sees(const LabelledView& v, const Eigen::Vector3d& p, double tolerance, int& u, int& w) {
  const Eigen::Vector3d q = v.T_world_camera.inverse() * p;
  if (q.z() <= 0) return false;
  const long x = std::lround(v.camera.fx * q.x() / q.z() + v.camera.cx);
  const long y = std::lround(v.camera.fy * q.y() / q.z() + v.camera.cy);
  if (x < 0 || y < 0 || x >= v.depth.cols || y >= v.depth.rows) return false;
  const float d = v.depth.at<float>(int(y), int(x));
  if (!(d > 0) || std::abs(d - q.z()) > tolerance) return false;
  u = int(x), w = int(y);
  return true;
}

// A uniform grid of points (cells of `cell` metres) for nearest-neighbour queries
// within one cell.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3f>& points, double cell)
      : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i)
      cells_[key(cell_of(points[i].cast<double>()))].push_back(int(i));
  }
  // Whether a point lies within `radius` (<= cell) of p.
  bool any_within(const Eigen::Vector3d& p, double radius) const {
    const Eigen::Vector3i c = cell_of(p);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const int i : it->second)
            if ((points_[size_t(i)].cast<double>() - p).squaredNorm() <= radius * radius)
              return true;
        }
    return false;
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t key(const Eigen::Vector3i& c) {
    return (int64_t(c.x()) & 0x1fffff) << 42 | (int64_t(c.y()) & 0x1fffff) << 21 |
           (int64_t(c.z()) & 0x1fffff);
  }
  const std::vector<Eigen::Vector3f>& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

int triangle_label(const io::LabelledMesh& m, const Eigen::Vector3i& t) {
  return m.labels[size_t(t[0])];  // mvcnet-synth's faces have one label on all vertices
}

}  // namespace

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Voronoi regions of the vertices, edges and face (Ericson, Real-Time Collision
  // Detection, 5.1.5).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

ViewLabelScores score_against_views(const io::LabelledMesh& map,
                                    const std::vector<LabelledView>& views, int classes,
                                    const EvaluateOptions& o) {
  ViewLabelScores out;
  out.vertices = int64_t(map.positions.size());
  eval::ConfusionMatrix confusion(classes);
  std::vector<int64_t> votes(size_t(classes) + 1);
  for (size_t i = 0; i < map.positions.size(); ++i) {
    std::fill(votes.begin(), votes.end(), 0);
    const Eigen::Vector3d p = map.positions[i].cast<double>();
    for (const auto& v : views) {
      int x, y;
      if (v.labels.empty() || !sees(v, p, o.depth_tolerance, x, y)) continue;
      const int l = v.labels.at<uint8_t>(y, x);
      if (l > classes)
        throw std::invalid_argument("a keyframe label is " + std::to_string(l) + ", the map has " +
                                    std::to_string(classes) +
                                    " classes: the labels and the model's classes differ");
      if (l >= 1) ++votes[size_t(l)];
    }
    const auto best = std::max_element(votes.begin() + 1, votes.end());
    if (*best == 0) continue;
    ++out.scored;
    const int predicted = map.labels[i] >= 0 && map.labels[i] <= classes ? map.labels[i] : 0;
    confusion.add(int64_t(best - votes.begin()), predicted);
  }
  out.scores = confusion.scores();
  out.counts = confusion.counts();
  return out;
}

SurfaceScores score_against_surface(const io::LabelledMesh& map, const io::LabelledMesh& truth,
                                    const std::vector<LabelledView>& views, int classes,
                                    const EvaluateOptions& o,
                                    const std::vector<LabelledView>* scanned) {
  if (truth.triangles.empty() || truth.labels.size() != truth.positions.size())
    throw std::invalid_argument("the true surface has no labelled triangles");
  // Void faces (label 0: the synthetic world's unlabelled clutter) are surface without a
  // class; a surface with no class at all is the file's fault.
  bool labelled = false;
  for (const auto& t : truth.triangles) {
    const int l = truth.labels[size_t(t[0])];
    if (l < 0 || l > classes)
      throw std::invalid_argument("a true face has label " + std::to_string(l) + ", not 0.." +
                                  std::to_string(classes));
    labelled = labelled || l > 0;
  }
  if (!labelled) throw std::invalid_argument("no true face has a label (a PLY without 'label'?)");
  // Faces without area have no closest point of their own (their edges belong to others).
  std::vector<Eigen::Vector3i> T;
  for (const auto& t : truth.triangles) {
    const Eigen::Vector3f a = truth.positions[size_t(t[0])], b = truth.positions[size_t(t[1])],
                          c = truth.positions[size_t(t[2])];
    if (!(a.allFinite() && b.allFinite() && c.allFinite()))
      throw std::invalid_argument("a true face has a non-finite vertex");
    if ((b - a).cross(c - a).norm() > 0) T.push_back(t);
  }
  if (T.empty()) throw std::invalid_argument("the true surface has no face with an area");
  SurfaceScores out;
  const size_t n = map.positions.size();
  std::vector<double> distance(n);
  std::vector<int> nearest_label(n);
  auto vertex = [&](int i) { return truth.positions[size_t(i)].cast<double>(); };
#pragma omp parallel for schedule(dynamic, 64)
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = map.positions[i].cast<double>();
    double best = 1e300;
    int label = 0;
    for (const auto& t : T) {
      const double d = (closest_point_on_triangle(p, vertex(t[0]), vertex(t[1]), vertex(t[2])) - p)
                           .squaredNorm();
      if (d < best) best = d, label = triangle_label(truth, t);
    }
    distance[i] = std::sqrt(best);
    nearest_label[i] = label;
  }
  if (n) {
    double sum = 0;
    for (const double d : distance) sum += d;
    out.mean_distance = sum / double(n);
    std::vector<double> sorted = distance;
    std::nth_element(sorted.begin(), sorted.begin() + long(n / 2), sorted.end());
    out.median_distance = sorted[n / 2];
  }
  eval::ConfusionMatrix confusion(classes);
  for (size_t i = 0; i < n; ++i) {
    if (distance[i] > o.distance_threshold || nearest_label[i] < 1 || nearest_label[i] > classes)
      continue;
    ++out.vertices_on_surface;
    const int predicted = map.labels[i] >= 0 && map.labels[i] <= classes ? map.labels[i] : 0;
    confusion.add(nearest_label[i], predicted);
  }
  out.labels = confusion.scores();
  out.label_counts = confusion.counts();

  // Completeness over the true surface the views see: points on a grid of barycentric
  // cells of each face, each weighted by its share of the face's area (so a long thin
  // face counts by its area, not by its number of points).
  const PointGrid grid(map.positions, o.distance_threshold);
  constexpr int kMaxSide = 4096;  // a face of up to 80 m at 2 cm
  auto seen_by = [&](const std::vector<LabelledView>& vs, const Eigen::Vector3d& p) {
    for (const auto& v : vs) {
      int x, y;
      if (sees(v, p, o.depth_tolerance, x, y)) return true;
    }
    return false;
  };
  int64_t seen = 0, scanned_seen = 0;
  double seen_area = 0, covered_area = 0, scanned_area = 0, scanned_covered = 0;
#pragma omp parallel for schedule(dynamic, 1) \
    reduction(+ : seen, scanned_seen, seen_area, covered_area, scanned_area, scanned_covered)
  for (size_t ti = 0; ti < T.size(); ++ti) {
    const auto& t = T[ti];
    const Eigen::Vector3d a = vertex(t[0]), b = vertex(t[1]), c = vertex(t[2]);
    const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    const int m =
        int(std::min<double>(kMaxSide, std::max(1.0, std::ceil(longest / o.sample_spacing))));
    const double weight = 0.5 * (b - a).cross(c - a).norm() / (m * (m + 1) / 2.0);
    for (int i = 0; i < m; ++i)
      for (int j = 0; i + j < m; ++j) {
        const Eigen::Vector3d p = a + (b - a) * ((i + 1.0 / 3) / m) + (c - a) * ((j + 1.0 / 3) / m);
        const bool visible = seen_by(views, p);
        const bool in_scan = scanned && (visible || seen_by(*scanned, p));
        if (!visible && !in_scan) continue;
        const bool covered = grid.any_within(p, o.distance_threshold);
        if (visible) {
          ++seen;
          seen_area += weight;
          if (covered) covered_area += weight;
        }
        if (in_scan) {
          ++scanned_seen;
          scanned_area += weight;
          if (covered) scanned_covered += weight;
        }
      }
  }
  out.samples_scanned = scanned_seen;
  out.completeness_scanned = scanned_area > 0 ? scanned_covered / scanned_area : 0;
  out.samples_seen = seen;
  out.completeness = seen_area > 0 ? covered_area / seen_area : 0;
  return out;
}

cv::Mat argmax_labels(const float* p, int64_t K, int64_t rows, int64_t cols, int width,
                      int height) {
  if (!p || K < 1 || K > 255 || rows < 1 || cols < 1 || width < 1 || height < 1)
    throw std::invalid_argument("argmax_labels: no probabilities, or more than 255 classes");
  cv::Mat labels(height, width, CV_8U);
  const int64_t P = rows * cols;
  const double sx = double(cols) / width, sy = double(rows) / height;
  for (int v = 0; v < height; ++v) {
    const int64_t r = std::min(int64_t((v + 0.5) * sy), rows - 1);
    for (int u = 0; u < width; ++u) {
      const int64_t c = std::min(int64_t((u + 0.5) * sx), cols - 1);
      const float* q = p + r * cols + c;
      int64_t best = 0;
      for (int64_t k = 1; k < K; ++k)
        if (q[k * P] > q[best * P]) best = k;  // strictly: ties keep the lower class
      labels.at<uint8_t>(v, u) = uint8_t(best + 1);
    }
  }
  return labels;
}

std::vector<int64_t> keyframe_vote_labels(const std::vector<Eigen::Vector3f>& points,
                                          const std::vector<LabelledView>& views, int classes,
                                          double depth_tolerance) {
  std::vector<int64_t> out(points.size(), 0);
#pragma omp parallel
  {
    std::vector<int64_t> votes(size_t(classes) + 1);
#pragma omp for schedule(static)
    for (size_t i = 0; i < points.size(); ++i) {
      std::fill(votes.begin(), votes.end(), 0);
      const Eigen::Vector3d p = points[i].cast<double>();
      for (const auto& v : views) {
        int x, y;
        if (v.labels.empty() || !sees(v, p, depth_tolerance, x, y)) continue;
        const int l = v.labels.at<uint8_t>(y, x);
        if (l >= 1 && l <= classes) ++votes[size_t(l)];
      }
      // max_element keeps the first of equals: the lowest class id.
      const auto best = std::max_element(votes.begin() + 1, votes.end());
      if (*best > 0) out[i] = int64_t(best - votes.begin());
    }
  }
  return out;
}

}  // namespace mvcnet::map
