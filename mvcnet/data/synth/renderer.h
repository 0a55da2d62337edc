// Renders RGB, depth (exact and as a Kinect-like sensor sees it) and labels of a scene.
#pragma once

#include <opencv2/core.hpp>

#include "mvcnet/data/synth/ray_caster.h"
#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/geometry/se3.h"

namespace mvcnet::data::synth {

struct SensorOptions {
  bool depth_noise = true;  // noise growing with z^2 and disparity quantisation
  bool depth_holes = true;  // missing depth at discontinuities, on dark/grazing surfaces
  double max_range = 4.5;   // metres; farther surfaces are missing
  double rgb_noise = 2.0;   // standard deviation in 8-bit levels
  bool blur = false;        // a 3x3 box blur of the colour image
  double exposure = 1.0;    // gain of this frame (the writer varies it smoothly)
};

struct RenderedFrame {
  cv::Mat rgb;         // CV_8UC3, BGR (OpenCV's order)
  cv::Mat depth_true;  // CV_32F metres, every pixel
  cv::Mat depth;       // CV_32F metres as sensed, 0 = missing
  cv::Mat labels;      // CV_8U, 0 = void, 1..13 (scene.h)
};

// Deterministic: noise is hashed from (seed, pixel), independent of the thread count.
RenderedFrame render(const Scene& scene, const RayCaster& caster, const geometry::Pose& T_world_cam,
                     const geometry::Pinhole& camera, const SensorOptions& options, uint64_t seed);

}  // namespace mvcnet::data::synth
