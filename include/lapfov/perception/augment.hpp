#pragma once
// Training-time augmentation for tip segmentation: one affine warp for flip, scale,
// rotation, crop and resize to the network input, then photometric jitter (brightness, contrast,
// hue, gamma), Gaussian blur and sensor noise. The phantom's Set 1 differs from training in
// lighting and Set 2 in background, which is what the photometric jitter is for.
//
// For real video, where one lab's few labelled frames must carry over to other videos, the
// effects that tell laparoscopic videos apart: white balance (per-channel gain), blood tint,
// smoke/haze, specular highlights, motion blur, the circular field stop and video compression;
// and copy-paste compositing (paste_instrument): instruments cut from other labelled frames,
// real or rendered, pasted with a random pose, scale and colour. Every effect is off by default
// and draws no random number while off, so existing configurations train bit-identically.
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

  // Laparoscopic-video effects (probability 0 = off).
  double channel_gain = 0.0;  ///< per-channel gain drawn in [1-g, 1+g] (white balance), 0 = off
  double blood_p = 0.0, blood_max = 0.3;  ///< red tint: green and blue scaled by 1 - s, s <= max
  double haze_p = 0.0, haze_max = 0.4;    ///< smoke: blend with a smooth whitish field, <= max
  double specular_p = 0.0;                ///< probability of specular highlights
  int specular_max = 6;                   ///< at most this many saturated spots
  double motion_blur_p = 0.0, motion_blur_max_px = 9.0;  ///< line kernel, odd length 3..max px
  /// Black out everything outside a random circle (the scope's field stop), centre within 5 % of
  /// the image centre, radius in [0.35, 0.65] x width; the mask is cleared outside it too.
  double field_stop_p = 0.0;
  /// Instrument recolouring: with this probability the masked pixels get their own
  /// desaturation (towards grey, up to 1), gain (log-uniform in [1/g, g], g = recolour_gain) and
  /// offset (up to +-recolour_offset), so that a dark shaft of one video and a bright metal one
  /// of another both read as instrument: the shape and texture count, not the colour.
  double recolour_p = 0.0;
  double recolour_gain = 2.0, recolour_offset = 0.25;
  double jpeg_p = 0.0;        ///< probability of a JPEG round trip
  int jpeg_quality_min = 30;  ///< quality drawn in [min, 95]

  // Copy-paste compositing (paste_instrument; the trainer draws the sources).
  double paste_p = 0.0;  ///< probability that a training image gets pasted instruments
  int paste_max = 2;     ///< 1..paste_max instruments per pasted image
  double paste_scale_min = 0.7, paste_scale_max = 1.3;  ///< zoom of the pasted instrument
  double paste_rotate_deg = 30.0;                       ///< max |rotation| of the pasted instrument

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

/// Pastes the instrument of (`src_rgb`, `src_mask`) onto (`rgb`, `mask`) in place: the source is
/// resized to the destination's width, then rotated (up to opt.paste_rotate_deg) and zoomed
/// (opt.paste_scale_min..max) about the destination's centre, flipped, shifted by up to a
/// quarter of the image and given its own colour gain; its edge is feathered (1 px) and it is not
/// drawn where the destination is black (outside the field stop). `mask` becomes the union.
/// Types as augment_sample's (CV_8UC3 RGB, CV_8UC1 {0,1}); the source may have any size.
void paste_instrument(cv::Mat& rgb, cv::Mat& mask, const cv::Mat& src_rgb, const cv::Mat& src_mask,
                      const AugmentOptions& opt, std::mt19937_64& rng);

}  // namespace lapfov::perception
