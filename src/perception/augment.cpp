#include "lapfov/perception/augment.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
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
  prob(blood_p, "blood_p");
  prob(haze_p, "haze_p");
  prob(specular_p, "specular_p");
  prob(motion_blur_p, "motion_blur_p");
  prob(field_stop_p, "field_stop_p");
  prob(jpeg_p, "jpeg_p");
  prob(recolour_p, "recolour_p");
  if (!(recolour_gain >= 1) || !(recolour_offset >= 0 && recolour_offset <= 1))
    throw std::invalid_argument("augment: need recolour_gain >= 1 and recolour_offset in [0,1]");
  prob(paste_p, "paste_p");
  if (!(channel_gain >= 0 && channel_gain < 1))
    throw std::invalid_argument("augment: channel_gain must be in [0,1)");
  if (!(blood_max >= 0 && blood_max < 1) || !(haze_max >= 0 && haze_max <= 1))
    throw std::invalid_argument("augment: blood_max must be in [0,1) and haze_max in [0,1]");
  if (specular_max < 1 || paste_max < 1)
    throw std::invalid_argument("augment: specular_max and paste_max must be >= 1");
  if (!(motion_blur_max_px >= 3))
    throw std::invalid_argument("augment: motion_blur_max_px must be >= 3");
  if (jpeg_quality_min < 1 || jpeg_quality_min > 95)
    throw std::invalid_argument("augment: jpeg_quality_min must be in [1,95]");
  if (!(paste_scale_min > 0 && paste_scale_max >= paste_scale_min) || !(paste_rotate_deg >= 0))
    throw std::invalid_argument(
        "augment: need 0 < paste_scale_min <= paste_scale_max and paste_rotate_deg >= 0");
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

namespace {

using Uniform = std::uniform_real_distribution<double>;

// A smooth random field in [0,1] of `size`: a 4x4 grid of uniform values, bicubically enlarged.
cv::Mat smooth_field(cv::Size size, std::mt19937_64& rng) {
  cv::Mat grid(4, 4, CV_32F);
  Uniform u01(0.0, 1.0);
  for (int i = 0; i < 16; ++i) grid.at<float>(i / 4, i % 4) = static_cast<float>(u01(rng));
  cv::Mat f;
  cv::resize(grid, f, size, 0, 0, cv::INTER_CUBIC);
  cv::max(f, 0.0, f);
  cv::min(f, 1.0, f);
  return f;
}

// The laparoscopic-video effects of `opt` on a CV_32FC3 image in [0,1] (mask: the field stop).
void video_effects(cv::Mat& img, cv::Mat& mask, const AugmentOptions& opt, std::mt19937_64& rng) {
  Uniform u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };
  auto happens = [&](double p) { return p > 0 && u01(rng) < p; };
  const int W = img.cols, H = img.rows;
  if (opt.channel_gain > 0) {
    const double g = opt.channel_gain;
    cv::multiply(img, cv::Scalar(uni(1 - g, 1 + g), uni(1 - g, 1 + g), uni(1 - g, 1 + g)), img);
  }
  if (happens(opt.recolour_p) && cv::countNonZero(mask) > 0) {
    const double desat = uni(0.0, 1.0), gl = std::log(opt.recolour_gain);
    const double gain = std::exp(uni(-gl, gl)),
                 off = uni(-opt.recolour_offset, opt.recolour_offset);
    cv::Mat grey, grey3, fg;
    cv::cvtColor(img, grey, cv::COLOR_RGB2GRAY);
    cv::merge(std::vector<cv::Mat>{grey, grey, grey}, grey3);
    cv::addWeighted(img, 1.0 - desat, grey3, desat, 0.0, fg);
    fg = fg * gain + cv::Scalar::all(off);
    cv::Mat a, a3;
    mask.convertTo(a, CV_32F);
    cv::GaussianBlur(a, a, cv::Size(0, 0), 1.0);
    cv::merge(std::vector<cv::Mat>{a, a, a}, a3);
    img = fg.mul(a3) + img.mul(cv::Scalar::all(1.0) - a3);
    cv::max(img, 0.0, img);
    cv::min(img, 1.0, img);
  }
  if (happens(opt.blood_p)) {
    const double t = uni(0.0, opt.blood_max);
    cv::multiply(img, cv::Scalar(1.0, 1.0 - t, 1.0 - 0.8 * t), img);
  }
  if (happens(opt.haze_p)) {
    const double a = uni(0.0, opt.haze_max);
    cv::Mat f = smooth_field(img.size(), rng) * a, f3;
    cv::merge(std::vector<cv::Mat>{f, f, f}, f3);
    const cv::Mat haze(img.size(), CV_32FC3, cv::Scalar(0.92, 0.9, 0.9));
    img = img.mul(cv::Scalar::all(1.0) - f3) + haze.mul(f3);
  }
  if (happens(opt.specular_p)) {
    cv::Mat spot = cv::Mat::zeros(img.size(), CV_32F);
    const int n = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(opt.specular_max));
    for (int i = 0; i < n; ++i) {
      const double r = std::max(1.5, uni(0.003, 0.012) * W);
      cv::ellipse(spot, cv::Point2d(uni(0, W), uni(0, H)), cv::Size2d(r, r * uni(0.3, 1.0)),
                  uni(0, 180), 0, 360, cv::Scalar(1.0), cv::FILLED, cv::LINE_AA);
    }
    cv::GaussianBlur(spot, spot, cv::Size(0, 0), std::max(0.6, 0.002 * W));
    cv::Mat s3;
    cv::merge(std::vector<cv::Mat>{spot, spot, spot}, s3);
    img = img.mul(cv::Scalar::all(1.0) - s3) + s3;
  }
  if (happens(opt.motion_blur_p)) {
    // Odd lengths and end points symmetric about the centre pixel: the blur does not shift the
    // image against its mask.
    const int half = 1 + static_cast<int>(uni(0.0, 0.5 * (opt.motion_blur_max_px - 3) + 0.999));
    const int len = 2 * half + 1;
    cv::Mat k = cv::Mat::zeros(len, len, CV_32F);
    const double a = uni(0, M_PI);
    const cv::Point d(cvRound(std::cos(a) * half), cvRound(std::sin(a) * half));
    cv::line(k, cv::Point(half, half) - d, cv::Point(half, half) + d, cv::Scalar(1.0), 1,
             cv::LINE_8);
    k /= cv::sum(k)[0];
    cv::filter2D(img, img, -1, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT_101);
  }
  if (happens(opt.field_stop_p)) {
    const cv::Point2d c(W * uni(0.45, 0.55), H * uni(0.45, 0.55));
    const double r = W * uni(0.35, 0.65);
    cv::Mat in = cv::Mat::zeros(img.size(), CV_8U);
    cv::circle(in, c, static_cast<int>(r), cv::Scalar(1), cv::FILLED, cv::LINE_AA);
    mask &= in;  // {0,1} & {0,1}
    cv::Mat a;
    in.convertTo(a, CV_32F);
    cv::GaussianBlur(a, a, cv::Size(0, 0), 1.0);
    cv::Mat a3;
    cv::merge(std::vector<cv::Mat>{a, a, a}, a3);
    img = img.mul(a3);
  }
}

// JPEG round trip at a quality in [opt.jpeg_quality_min, 95].
void jpeg_round_trip(cv::Mat& img, const AugmentOptions& opt, std::mt19937_64& rng) {
  const int q = opt.jpeg_quality_min + static_cast<int>(rng() % (96 - opt.jpeg_quality_min));
  cv::Mat u8, bgr;
  img.convertTo(u8, CV_8UC3, 255.0);
  cv::cvtColor(u8, bgr, cv::COLOR_RGB2BGR);  // the encoder's chroma planes are those of BGR input
  std::vector<uchar> buf;
  cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, q});
  cv::cvtColor(cv::imdecode(buf, cv::IMREAD_COLOR), u8, cv::COLOR_BGR2RGB);
  u8.convertTo(img, CV_32FC3, 1.0 / 255.0);
}

}  // namespace

void paste_instrument(cv::Mat& rgb, cv::Mat& mask, const cv::Mat& src_rgb, const cv::Mat& src_mask,
                      const AugmentOptions& opt, std::mt19937_64& rng) {
  if (rgb.type() != CV_8UC3 || mask.type() != CV_8UC1 || rgb.size() != mask.size() ||
      src_rgb.type() != CV_8UC3 || src_mask.type() != CV_8UC1 || src_rgb.size() != src_mask.size())
    throw std::invalid_argument(
        "paste_instrument: need CV_8UC3 images and CV_8UC1 masks of their image's size");
  Uniform u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };
  const double W = rgb.cols, H = rgb.rows;
  // Source -> destination: fit the width, then rotate/zoom/flip about the centre and shift.
  const double s0 = W / src_rgb.cols;
  const double zoom =
      s0 * std::exp(uni(std::log(opt.paste_scale_min), std::log(opt.paste_scale_max)));
  const double ang = uni(-opt.paste_rotate_deg, opt.paste_rotate_deg) * M_PI / 180.0;
  const double fx = u01(rng) < 0.5 ? -1.0 : 1.0, fy = u01(rng) < 0.5 ? -1.0 : 1.0;
  const double ca = std::cos(ang) * zoom, sa = std::sin(ang) * zoom;
  const cv::Point2d cs(0.5 * src_rgb.cols, 0.5 * src_rgb.rows);
  const cv::Point2d cd(0.5 * W + uni(-0.25, 0.25) * W, 0.5 * H + uni(-0.25, 0.25) * H);
  cv::Matx23d A(ca * fx, -sa * fy, 0, sa * fx, ca * fy, 0);
  A(0, 2) = cd.x - (A(0, 0) * cs.x + A(0, 1) * cs.y);
  A(1, 2) = cd.y - (A(1, 0) * cs.x + A(1, 1) * cs.y);
  cv::Mat img_w, msk_w;
  cv::warpAffine(src_rgb, img_w, A, rgb.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpAffine(src_mask, msk_w, A, rgb.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  // Nothing is drawn on the black outside the destination's field stop.
  cv::Mat grey, fov;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::erode(grey > 8, fov, cv::Mat(), cv::Point(-1, -1), 2);
  msk_w &= fov / 255;
  if (cv::countNonZero(msk_w) == 0) return;
  cv::Mat a;
  msk_w.convertTo(a, CV_32F);
  cv::GaussianBlur(a, a, cv::Size(0, 0), 1.0);
  cv::Mat a3, src_f, dst_f;
  cv::merge(std::vector<cv::Mat>{a, a, a}, a3);
  img_w.convertTo(src_f, CV_32FC3, 1.0 / 255.0);
  rgb.convertTo(dst_f, CV_32FC3, 1.0 / 255.0);
  const double g = 0.2;
  cv::multiply(src_f, cv::Scalar(uni(1 - g, 1 + g), uni(1 - g, 1 + g), uni(1 - g, 1 + g)), src_f);
  cv::Mat out = src_f.mul(a3) + dst_f.mul(cv::Scalar::all(1.0) - a3);
  out.convertTo(rgb, CV_8UC3, 255.0);
  cv::max(mask, msk_w, mask);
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
  video_effects(img, out.mask, opt, rng);
  cv::max(img, 0.0, img);
  cv::min(img, 1.0, img);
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
  if (opt.jpeg_p > 0 && u01(rng) < opt.jpeg_p) jpeg_round_trip(img, opt, rng);
  out.image = img;
  return out;
}

}  // namespace lapfov::perception
