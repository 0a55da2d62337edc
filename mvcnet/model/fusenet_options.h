#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace mvcnet::model {

// How metric depth becomes the depth branch's input. The network always receives
// RGB in [0, 1] and depth in metres; normalisation is part of the model, so an
// exported TorchScript module takes the same raw inputs.
enum class DepthNormalization {
  // depth / max_depth, clamped to [0, 1]; missing depth stays 0. The default: the same
  // surface gives the same input in every view, which multi-view training relies on.
  kScale,
  // Per image, valid depths mapped linearly onto [0, 1] (FuseNet users' practice).
  kMinMax,
};

struct FuseNetOptions {
  int64_t num_classes = 13;  // K: labels 1..K map to scores 0..K-1, void (0) excluded
  double width = 1.0;        // channel multiplier (1 = VGG16 widths)
  int64_t fused_blocks = 3;  // F: depth blocks 1..F are fused into RGB ("SF3")
  double dropout = 0.5;      // after pool3-5 and the first conv of decoder blocks 5-3
  std::array<double, 3> rgb_mean{0.485, 0.456, 0.406};  // ImageNet, for VGG16 weights
  std::array<double, 3> rgb_std{0.229, 0.224, 0.225};
  DepthNormalization depth_normalization = DepthNormalization::kScale;
  double max_depth = 10.0;  // metres, for kScale

  // Channels of a VGG16 layer of `full` channels at this width (at least 1).
  int64_t channels(int64_t full) const;
  // Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

// The VGG16 channel plan, shared by the model and its documentation.
inline const std::array<int64_t, 5> kEncoderChannels{64, 128, 256, 512, 512};
inline const std::array<int64_t, 5> kEncoderConvs{2, 2, 3, 3, 3};
// Decoder block b (0 = the one after the last pooling) output channels of each conv.
inline const std::array<std::vector<int64_t>, 5> kDecoderChannels{
    std::vector<int64_t>{512, 512, 512}, std::vector<int64_t>{512, 512, 256},
    std::vector<int64_t>{256, 256, 128}, std::vector<int64_t>{128, 64}, std::vector<int64_t>{64}};
constexpr int64_t kNumScales = 5;

// Downsampling factor of decoder scale s (0 = coarsest): 16, 8, 4, 2, 1.
inline int64_t scale_factor(int64_t s) { return int64_t(1) << (kNumScales - 1 - s); }

std::string to_string(DepthNormalization n);
DepthNormalization depth_normalization_from_string(const std::string& s);

}  // namespace mvcnet::model
