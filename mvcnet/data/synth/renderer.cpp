#include "mvcnet/data/synth/renderer.h"

#include <ATen/Parallel.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "mvcnet/data/synth/random.h"

namespace mvcnet::data::synth {
namespace {

Eigen::Vector3f albedo_at(const Material& m, const Eigen::Vector3d& local, uint32_t instance) {
  const double u = local.x() / m.scale, v = local.y() / m.scale;
  switch (m.pattern) {
    case Pattern::kFlat:
      return m.albedo;
    case Pattern::kStripes:
      return (int(std::floor(u)) & 1) ? m.albedo2 : m.albedo;
    case Pattern::kChecker:
      return ((int(std::floor(u)) + int(std::floor(v))) & 1) ? m.albedo2 : m.albedo;
    case Pattern::kGrain: {  // planks with a grain
      const double g = 0.5 + 0.5 * std::sin(u * 12.0 + 3.0 * std::sin(v * 2.0));
      const float w =
          float(0.35 * g + 0.15 * hash_uniform(uint64_t(int64_t(std::floor(v))) * 977 + instance));
      return m.albedo * (1 - w) + m.albedo2 * w;
    }
    case Pattern::kNoise: {  // blotchy value noise on a grid of `scale`
      const int64_t iu = int64_t(std::floor(u * 4)), iv = int64_t(std::floor(v * 4));
      const float w =
          float(hash_uniform(uint64_t(iu) * 73856093ULL ^ uint64_t(iv) * 19349663ULL ^ instance));
      return m.albedo * (1 - w) + m.albedo2 * w;
    }
  }
  return m.albedo;
}

// Linear [0, 1] -> gamma 2.2 in 8-bit levels, tabulated (pow per channel dominated).
struct Gamma {
  static constexpr int kSize = 4096;
  float table[kSize + 1];
  Gamma() {
    for (int i = 0; i <= kSize; ++i)
      table[i] = float(std::pow(double(i) / kSize, 1.0 / 2.2) * 255.0);
  }
  uint8_t operator()(float linear, double noise) const {
    const float x = std::clamp(linear, 0.0f, 1.0f) * kSize;
    const double v = table[int(x + 0.5f)] + noise;
    return static_cast<uint8_t>(std::clamp(v + 0.5, 0.0, 255.0));
  }
};
const Gamma kGamma;

}  // namespace

RenderedFrame render(const Scene& scene, const RayCaster& caster, const geometry::Pose& T_world_cam,
                     const geometry::Pinhole& cam, const SensorOptions& opt, uint64_t seed) {
  const int H = int(cam.height), W = int(cam.width);
  RenderedFrame f;
  f.rgb.create(H, W, CV_8UC3);
  f.depth_true.create(H, W, CV_32F);
  f.depth.create(H, W, CV_32F);
  f.labels.create(H, W, CV_8U);
  cv::Mat grazing(H, W, CV_8U), absorbing(H, W, CV_8U);
  const Eigen::Matrix3d R = T_world_cam.rotation();
  const Eigen::Vector3d origin = T_world_cam.translation();
  const uint64_t key = mix64(seed);

  at::parallel_for(0, H, 8, [&](int64_t r0, int64_t r1) {
    for (int v = int(r0); v < int(r1); ++v) {
      auto* rgb = f.rgb.ptr<cv::Vec3b>(v);
      auto* zt = f.depth_true.ptr<float>(v);
      auto* lab = f.labels.ptr<uint8_t>(v);
      auto* gr = grazing.ptr<uint8_t>(v);
      auto* ab = absorbing.ptr<uint8_t>(v);
      for (int u = 0; u < W; ++u) {
        // Camera ray with z = 1, so the hit parameter is the depth.
        const Eigen::Vector3d ray_cam((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d d = R * ray_cam;
        const Hit hit = caster.cast(origin, d);
        zt[u] = float(hit.t);
        lab[u] = hit.label;
        const Material& m = *hit.material;
        const Eigen::Vector3f albedo = albedo_at(m, hit.local, hit.instance);
        Eigen::Vector3f colour;
        if (m.emissive) {
          colour = albedo * 1.1f;
        } else {
          float light = scene.ambient;
          for (const auto& l : scene.lights) {
            const Eigen::Vector3d to_light = l.position - hit.point;
            const double dist2 = to_light.squaredNorm();
            const double cosine = hit.normal.dot(to_light) / std::sqrt(dist2);
            if (cosine > 0) light += float(l.intensity * cosine * 4.0 / (2.0 + dist2));
          }
          colour = albedo * light;
        }
        colour *= float(opt.exposure);
        const uint64_t pk =
            key ^ (uint64_t(v) * 0x9E3779B1ULL + uint64_t(u)) * 0x2545F4914F6CDD1DULL;
        const double n = opt.rgb_noise;
        // BGR for OpenCV.
        rgb[u] = cv::Vec3b(kGamma(colour.z(), n * hash_normal(pk + 1)),
                           kGamma(colour.y(), n * hash_normal(pk + 2)),
                           kGamma(colour.x(), n * hash_normal(pk + 3)));
        const double cos_view = std::abs(hit.normal.dot(d)) / d.norm();
        gr[u] = cos_view < 0.12;
        ab[u] = m.absorbing;
      }
    }
  });
  if (opt.blur) cv::blur(f.rgb, f.rgb, cv::Size(3, 3));

  // The sensor: holes, then noise and disparity quantisation (Kinect v1-like: 7.5 cm
  // baseline, 580 px focal length of its 640-wide IR camera, 1/8 px disparity steps),
  // whatever the rendered resolution.
  const double fb = 0.075 * 580.0;
  at::parallel_for(0, H, 8, [&](int64_t r0, int64_t r1) {
    for (int v = int(r0); v < int(r1); ++v) {
      const float* zt = f.depth_true.ptr<float>(v);
      float* z = f.depth.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const double z0 = zt[u];
        bool missing = z0 > opt.max_range;
        const uint64_t pk = key ^ 0xD1B54A32D192ED03ULL ^
                            (uint64_t(v) * 0x9E3779B1ULL + uint64_t(u)) * 0x9E6C63D0676A9A99ULL;
        if (opt.depth_holes && !missing) {
          missing = grazing.at<uint8_t>(v, u) ||
                    (absorbing.at<uint8_t>(v, u) && hash_uniform(pk) < 0.9) ||
                    hash_uniform(pk + 7) < 0.003;
          // The far side of a depth discontinuity (the projector's shadow).
          for (auto [dv, du] : {std::pair{0, -1}, {0, 1}, {-1, 0}, {1, 0}}) {
            const int vv = v + dv, uu = u + du;
            if (vv < 0 || vv >= H || uu < 0 || uu >= W) continue;
            if (z0 - f.depth_true.at<float>(vv, uu) > 0.04 * z0) missing = true;
          }
        }
        double zs = z0;
        if (opt.depth_noise && !missing) {
          const double sigma = 0.0012 + 0.0019 * (z0 - 0.4) * (z0 - 0.4);
          zs = z0 + sigma * hash_normal(pk + 11);
          const double disparity = std::round(fb / zs * 8.0) / 8.0;
          zs = fb / disparity;
        }
        z[u] = missing ? 0.0f : float(zs);
      }
    }
  });
  return f;
}

}  // namespace mvcnet::data::synth
