#include "lapfov/perception/augment.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "lapfov/perception/preprocess.hpp"

namespace lapfov::perception {

void AugmentOptions::validate() const {
  auto prob = [](double p, const char* name) {
    if (!(p >= 0.0 && p <= 1.0))
      throw std::invalid_argument(std::string("augment: ") + name + " must be in [0,1]");
  };
  prob(hflip_p, "hflip_p");
  prob(vflip_p, "vflip_p");
  prob(blur_p, "blur_p");
  prob(crop_tip_p, "crop_tip_p");
  if (crop_height < 0 || crop_width < 0 || (crop_height > 0) != (crop_width > 0))
    throw std::invalid_argument("augment: crop_height and crop_width must both be 0 or both > 0");
  if (!(scale_min > 0.0 && scale_max >= scale_min))
    throw std::invalid_argument("augment: need 0 < scale_min <= scale_max");
  if (!(gamma_min > 0.0 && gamma_max >= gamma_min))
    throw std::invalid_argument("augment: need 0 < gamma_min <= gamma_max");
  if (rotate_deg < 0 || brightness < 0 || contrast < 0 || contrast >= 1 || hue_deg < 0 ||
      blur_sigma_max_px < 0 || noise_sigma_max < 0)
    throw std::invalid_argument(
        "augment: rotate_deg, brightness, hue_deg, blur_sigma_max_px, noise_sigma_max must be "
        ">= 0 and contrast in [0,1)");
}

AugmentedSample augment_sample(const cv::Mat& rgb, const cv::Mat& mask, int out_h, int out_w,
                               const AugmentOptions& opt, std::mt19937_64& rng) {
  if (rgb.type() != CV_8UC3 || mask.type() != CV_8UC1 || rgb.size() != mask.size())
    throw std::invalid_argument("augment_sample: need CV_8UC3 image and CV_8UC1 mask, same size");
  if (out_h <= 0 || out_w <= 0) throw std::invalid_argument("augment_sample: bad output size");
  if (opt.enabled && opt.crop_height > 0 && (opt.crop_height > out_h || opt.crop_width > out_w))
    throw std::invalid_argument("augment_sample: crop larger than the network input");
  AugmentedSample out;
  const cv::Size out_size(out_w, out_h);
  if (!opt.enabled) {
    out.image = rgb_to_float(rgb, out_w, out_h);
    cv::resize(mask, out.mask, out_size, 0, 0, cv::INTER_NEAREST);
    return out;
  }
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };

  // Geometry: out = S_out * R * Z * F (in - c), mapping a zoomed/rotated/flipped window around a
  // random centre c of the input to the output frame.
  const double W = rgb.cols, H = rgb.rows;
  const double zoom = std::exp(uni(std::log(opt.scale_min), std::log(opt.scale_max)));
  const double ang = uni(-opt.rotate_deg, opt.rotate_deg) * M_PI / 180.0;
  const double fx = u01(rng) < opt.hflip_p ? -1.0 : 1.0;
  const double fy = u01(rng) < opt.vflip_p ? -1.0 : 1.0;
  // The window's half extent in input pixels; the centre may move so the window stays inside the
  // image when zooming in, and by up to the margin when zooming out (border reflected).
  const double half_w = 0.5 * W / zoom, half_h = 0.5 * H / zoom;
  const double mx = std::abs(0.5 * W - half_w), my = std::abs(0.5 * H - half_h);
  const double cx = 0.5 * W + uni(-mx, mx), cy = 0.5 * H + uni(-my, my);
  const double sx = out_w / (2.0 * half_w), sy = out_h / (2.0 * half_h);
  const double ca = std::cos(ang), sa = std::sin(ang);
  // A = diag(sx, sy) * R(ang) * diag(fx, fy); t = out_centre - A c.
  cv::Matx23d A(sx * ca * fx, -sx * sa * fy, 0, sy * sa * fx, sy * ca * fy, 0);
  A(0, 2) = 0.5 * out_w - (A(0, 0) * cx + A(0, 1) * cy);
  A(1, 2) = 0.5 * out_h - (A(1, 0) * cx + A(1, 1) * cy);
  // Pixel-centre convention: OpenCV maps integer pixel coordinates, so shift by half a pixel.
  A(0, 2) += 0.5 * (A(0, 0) + A(0, 1)) - 0.5;
  A(1, 2) += 0.5 * (A(1, 0) + A(1, 1)) - 0.5;
  cv::Size warp_size = out_size;
  if (opt.crop_height > 0) {
    // Window offset inside the virtual out_w x out_h frame.
    double ox = uni(0.0, out_w - opt.crop_width), oy = uni(0.0, out_h - opt.crop_height);
    std::vector<cv::Point> fg;
    if (u01(rng) < opt.crop_tip_p) cv::findNonZero(mask, fg);
    if (!fg.empty()) {
      const cv::Point p = fg[static_cast<size_t>(rng() % fg.size())];
      const double u = A(0, 0) * p.x + A(0, 1) * p.y + A(0, 2);
      const double v = A(1, 0) * p.x + A(1, 1) * p.y + A(1, 2);
      ox = std::clamp(u - uni(0.15, 0.85) * opt.crop_width, 0.0, double(out_w - opt.crop_width));
      oy = std::clamp(v - uni(0.15, 0.85) * opt.crop_height, 0.0, double(out_h - opt.crop_height));
    }
    A(0, 2) -= std::floor(ox);
    A(1, 2) -= std::floor(oy);
    warp_size = cv::Size(opt.crop_width, opt.crop_height);
  }
  cv::Mat warped;
  cv::warpAffine(rgb, warped, A, warp_size, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  cv::warpAffine(mask, out.mask, A, warp_size, cv::INTER_NEAREST, cv::BORDER_REFLECT_101);

  cv::Mat img = rgb_to_float(warped, warped.cols, warped.rows);
  // Hue in HSV (float HSV has H in degrees).
  const double dh = uni(-opt.hue_deg, opt.hue_deg);
  if (dh != 0.0) {
    cv::Mat hsv;
    cv::cvtColor(img, hsv, cv::COLOR_RGB2HSV);
    std::vector<cv::Mat> ch;
    cv::split(hsv, ch);
    ch[0] += dh;
    cv::Mat lo = ch[0] < 0, hi = ch[0] >= 360;
    cv::add(ch[0], 360.0, ch[0], lo);
    cv::subtract(ch[0], 360.0, ch[0], hi);
    cv::merge(ch, hsv);
    cv::cvtColor(hsv, img, cv::COLOR_HSV2RGB);
  }
  const double c = uni(1.0 - opt.contrast, 1.0 + opt.contrast);
  const double b = uni(-opt.brightness, opt.brightness);
  const cv::Scalar mean = cv::mean(img);
  img = (img - mean) * c + mean + cv::Scalar::all(b);
  cv::max(img, 0.0, img);
  cv::min(img, 1.0, img);
  const double g = std::exp(uni(std::log(opt.gamma_min), std::log(opt.gamma_max)));
  cv::pow(img, g, img);
  if (u01(rng) < opt.blur_p && opt.blur_sigma_max_px > 0) {
    const double s = uni(0.3, std::max(0.3, opt.blur_sigma_max_px));
    cv::GaussianBlur(img, img, cv::Size(0, 0), s);
  }
  const double ns = uni(0.0, opt.noise_sigma_max);
  if (ns > 0) {
    cv::Mat noise(img.size(), CV_32FC3);
    // cv::randn uses OpenCV's global RNG; seed a local one from ours to stay reproducible.
    cv::RNG cvrng(rng());
    cvrng.fill(noise, cv::RNG::NORMAL, 0.0, ns);
    img += noise;
  }
  cv::max(img, 0.0, img);
  cv::min(img, 1.0, img);
  out.image = img;
  return out;
}

}  // namespace lapfov::perception
