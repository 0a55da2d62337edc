// Pictures of a labelled map (our own rasteriser: Open3D's offscreen renderer needs EGL
// or a display, which a headless CI machine may lack): a top view (orthographic, looking down, the
// ceiling cut away) and a perspective view from above, on the side the cameras were
// (back faces culled, so walls seen from behind do not hide the room), each surface in the paper's
// palette with Lambertian shading, and a legend of the classes shown.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "mvcnet/io/ply.h"
#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

// `up`: the world's up direction; `viewpoint`: where the cameras were (their mean
// position); `class_names`: labels 1..K. BGR, 8-bit; a mesh
// without triangles gives an error naming `where`.
cv::Mat render_map(const io::LabelledMesh& mesh, const Eigen::Vector3d& up,
                   const Eigen::Vector3d& viewpoint, const std::vector<std::string>& class_names,
                   const RenderOptions& options, const std::string& where);

}  // namespace mvcnet::map
