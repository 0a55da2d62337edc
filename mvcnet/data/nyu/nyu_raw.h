// NYU Depth v2 raw recordings: r-<timestamp>-<n>.ppm colour, d-<timestamp>-<n>.pgm
// Kinect depth (raw disparity counts; little-endian 16-bit samples despite the PGM
// header), matched by timestamp; conversion to metres and registration into the
// colour camera with the dataset's published calibration.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "mvcnet/geometry/pinhole.h"

namespace mvcnet::data::nyu {

// The calibration of the NYU Depth v2 toolbox (camera_params.m, calibrated with the
// RGBDemo tool): intrinsics and distortion (k1 k2 p1 p2 k3, OpenCV model) of both
// cameras, and the rigid transform from depth-camera to colour-camera coordinates.
// The toolbox stores it in a sign-flipped form (R = -reshape(list), T = [t_x t_z t_y]):
// X_rgb = -(L' X_d) + T up to a global sign that cancels in the projection, i.e.
// X_rgb = L' X_d - T for the row-major list L; the colour camera sits 2.5 cm to the
// +x side of the depth camera. Pixel coordinates are 0-based here (OpenCV, as the
// calibration tool); the toolbox's meshgrid(1:640) shifts them by one pixel.
struct Calibration {
  geometry::Pinhole rgb{5.1885790117450188e+02,
                        5.1946961112127485e+02,
                        3.2558244941119034e+02,
                        2.5373616633400465e+02,
                        640,
                        480};
  double rgb_distortion[5] = {2.0796615318809061e-01, -5.8613825163911781e-01,
                              7.2231363135888329e-04, 1.0479627195765181e-03,
                              4.9856986684705107e-01};
  geometry::Pinhole depth{5.8262448167737955e+02,
                          5.8269103270988637e+02,
                          3.1304475870804731e+02,
                          2.3844389626620386e+02,
                          640,
                          480};
  double depth_distortion[5] = {-9.9897236553084481e-02, 3.9065324602765344e-01,
                                1.9290592870229277e-03, -1.9422022475975055e-03,
                                -5.1031725053400578e-01};
  double R_rgb_depth[9] = {9.9997798940829263e-01, -5.0359919480810989e-03, -4.3196624923060242e-03,
                           5.0518419386157446e-03, 9.9998051861143999e-01,  3.6662365748484798e-03,
                           4.3011152014118693e-03, -3.6879781309514218e-03, 9.9998394948385538e-01};
  double t_rgb_depth[3] = {-2.5031875059141302e-02, 2.9342312935846411e-04,
                           -6.6238747008330102e-04};
  double depth_param1 = 351.3, depth_param2 = 1092.5;  // metres = p1 / (p2 - raw)
  double max_depth = 10.0;
};

// 16-bit PGM (P5, maxval 65535) with little-endian samples, as the NYU raw dumps store
// them. Errors name the file.
cv::Mat read_raw_depth(const std::string& path);
// Raw counts -> metres: p1 / (p2 - raw), clamped to [0, max_depth]; raw >= p2 (2047 =
// no measurement) -> 0.
cv::Mat raw_depth_to_metres(const cv::Mat& raw, const Calibration& c = {});
// Depth-camera depth (metres) -> depth in the (distorted) colour image's pixels: each
// depth pixel is undistorted, lifted, moved into the colour camera and projected with
// its distortion; the nearest surface wins where several land on one pixel; 0 = none.
cv::Mat register_depth_to_rgb(const cv::Mat& depth_metres, const Calibration& c = {});

struct RawFrame {
  double time = 0;
  std::string rgb, depth;  // file names in the scene folder
};
// Colour frames of a raw scene folder, each with the depth frame nearest in time
// (within max_dt seconds; others dropped), in time order.
std::vector<RawFrame> list_raw_frames(const std::string& scene_dir, double max_dt = 0.05);
// Timestamp of a raw file name "r-1294439283.377657-2919325340.ppm" (seconds).
double raw_timestamp(const std::string& file_name);

}  // namespace mvcnet::data::nyu
