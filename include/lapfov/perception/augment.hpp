#pragma once
// Training-time augmentation for tip segmentation: one affine warp for flip, scale,
// rotation, crop and resize to the network input, then photometric jitter (brightness, contrast,
// hue, gamma), Gaussian blur and sensor noise. The phantom's Set 1 differs from training in
// lighting and Set 2 in background, which is what the photometric jitter is for.
#include <cstdint>
#include <random>
#include <string>

#include <opencv2/core.hpp>

namespace lapfov::perception {

struct AugmentOptions {
  bool enabled = true;
  double hflip_p = 0.5, vflip_p = 0.0;
  double scale_min = 0.8, scale_max = 1.25;  ///< zoom factor applied around a random centre
  double rotate_deg = 10.0;                  ///< max |rotation| [deg]
  double brightness = 0.15;                  ///< max |additive shift| in [0,1] units
  double contrast = 0.25;                    ///< factor drawn in [1-c, 1+c]
  double hue_deg = 10.0;                     ///< max |hue shift| [deg]
  double gamma_min = 0.7, gamma_max = 1.4;
  double blur_p = 0.3, blur_sigma_max_px = 1.5;
  double noise_sigma_max = 0.03;  ///< max std of additive Gaussian noise in [0,1] units
  /// Train on crop_height x crop_width windows of the (warped) full-size input instead of the
  /// whole frame: the network is fully convolutional, so it still runs on whole frames, and a
  /// step costs a quarter at half the side. 0 = no crop. With probability crop_tip_p the window
  /// is placed to contain a tip pixel, so the rare class is not starved.
  int crop_height = 0, crop_width = 0;
  double crop_tip_p = 0.6;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct AugmentedSample {
  cv::Mat image;  ///< CV_32FC3 RGB in [0,1], out_h x out_w (crop size if cropping)
  cv::Mat mask;   ///< CV_8UC1 {0,1}, same size
};

/// `rgb`: CV_8UC3; `mask`: CV_8UC1 {0,1} of the same size. With `opt.enabled == false` this only
/// resizes (linear for the image, nearest for the mask), which is also what inference does.
AugmentedSample augment_sample(const cv::Mat& rgb, const cv::Mat& mask, int out_h, int out_w,
                               const AugmentOptions& opt, std::mt19937_64& rng);

}  // namespace lapfov::perception
