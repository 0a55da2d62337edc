// Scores of a labelled map (mvcnet-map --evaluate):
// - against labelled views: each map vertex projected into every view that sees it (its
//   depth there within depth_tolerance of the view's measurement) takes the label most
//   of those views give it; 3D label accuracy and mIoU are the paper's scores over the
//   vertices that have one (eval::ConfusionMatrix, unlabelled vertices count as wrong).
// - against the true surface (the synthetic world's mesh.ply): each vertex's distance to
//   it (mean, median), completeness (the share of the true surface that a view sees, by
//   area, sampled every sample_spacing, with a map vertex within distance_threshold), and the
//   label scores of the vertices within distance_threshold against the nearest true face.
//   Given the scanned views too (every frame of the sequence files at its true pose), also
//   the completeness of the surface any of those sees (evaluate.scanned).
// - the keyframe vote (the 3D baseline without fusion, scored like the map by the ScanNet
//   benchmark's rules in build_map): each point takes the label most of the keyframes
//   seeing it give it (their own argmax labels; the depth test of the scores above), ties
//   to the lowest class id, 0 where no keyframe sees it.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "mvcnet/eval/confusion_matrix.h"
#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/io/ply.h"
#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

struct LabelledView {
  cv::Mat depth;   // CV_32F metres, 0 = missing
  cv::Mat labels;  // CV_8U, 0 = void; empty when the view is used for visibility only
  geometry::Pinhole camera;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

struct ViewLabelScores {
  eval::SegmentationScores scores;
  std::vector<int64_t> counts;  // the confusion matrix's (eval::ConfusionMatrix::counts)
  int64_t vertices = 0;         // of the map
  int64_t scored = 0;           // seen by a view with a non-void label there
};

struct SurfaceScores {
  double mean_distance = 0, median_distance = 0;  // metres, map vertices to the true surface
  double completeness = 0;
  int64_t samples_seen = 0;           // true-surface samples a view sees
  int64_t vertices_on_surface = 0;    // within distance_threshold
  eval::SegmentationScores labels;    // of those vertices against the nearest true face
  std::vector<int64_t> label_counts;  // their confusion matrix's counts
  // With scanned views: the share of the surface any of them sees (by area) with a map
  // vertex within distance_threshold, and its samples.
  double completeness_scanned = 0;
  int64_t samples_scanned = 0;
};

ViewLabelScores score_against_views(const io::LabelledMesh& map,
                                    const std::vector<LabelledView>& views, int classes,
                                    const EvaluateOptions& options);

// `truth` must have triangles with labels; `map` is in the truth's frame.
SurfaceScores score_against_surface(const io::LabelledMesh& map, const io::LabelledMesh& truth,
                                    const std::vector<LabelledView>& views, int classes,
                                    const EvaluateOptions& options,
                                    const std::vector<LabelledView>* scanned = nullptr);

// A view's labels at its depth's resolution from class probabilities [K][rows][cols]:
// each depth pixel takes the argmax (ties: the lowest class) of the probabilities of the
// pixel covering it (SemanticVolume::integrate's nearest-pixel rule); labels 1..K, CV_8U.
cv::Mat argmax_labels(const float* probabilities, int64_t classes, int64_t rows, int64_t cols,
                      int width, int height);

// The keyframe vote at each point (same frame as the views'): the label most of the views
// that see it give it (`sees`: in front, in the image, its depth within depth_tolerance
// of the view's; void and labels above `classes` cast no vote), ties to the lowest class
// id; 0 where no view votes.
std::vector<int64_t> keyframe_vote_labels(const std::vector<Eigen::Vector3f>& points,
                                          const std::vector<LabelledView>& views, int classes,
                                          double depth_tolerance);

// The point of triangle (a, b, c) closest to p.
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace mvcnet::map
