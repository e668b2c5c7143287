#pragma once
// Architecture and depth-range options of RoboDepth's disparity network (no LibTorch here, so
// configs and tools can carry them without compiling torch).
#include <vector>

namespace lapfov::perception {

struct DepthNetOptions {
  double width_mult = 1.0;    ///< channel multiplier (1.0 = ResNet-18 widths 64..512)
  double min_depth_m = 0.01;  ///< Dmin of Eq. (1) [m]
  double max_depth_m = 1.0;   ///< Dmax of Eq. (1) [m]
  /// Depth the untrained net predicts everywhere [m]: the disparity head's bias starts at the
  /// matching logit so training does not begin at ~2*Dmin (sigmoid(0) = 0.5). 0 = bias 0.
  double init_depth_m = 0.1;
  static constexpr int kNumScales = 4;
  static constexpr int kStride = 32;  ///< input H and W must be multiples of this
  /// ... and at least this: the deepest features (1/32) must be 2 px a side for the decoder's
  /// reflection padding.
  static constexpr int kMinSide = 2 * kStride;
  /// Throws std::invalid_argument ("WHAT must be multiples of 32, at least 64, got WxH").
  static void check_input_size(int width, int height, const char* what);

  /// Throws std::invalid_argument naming the offending field.
  void validate() const;
  /// Encoder/decoder channel counts after the multiplier (at least 4 each).
  std::vector<int> encoder_channels() const;
  std::vector<int> decoder_channels() const;
};

}  // namespace lapfov::perception
