#include "lapfov/planning/heatmap.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace lapfov::planning {

TipHistogram::TipHistogram(int bins) {
  if (bins < 2 || bins > 4096)
    throw std::invalid_argument("TipHistogram: bins must be in [2, 4096], got " +
                                std::to_string(bins));
  counts_ = cv::Mat::zeros(bins, bins, CV_64FC1);
}

TipHistogram TipHistogram::from_counts(const cv::Mat& counts) {
  if (counts.empty() || counts.type() != CV_64FC1 || counts.rows != counts.cols)
    throw std::invalid_argument("tip histogram must be a square float64 matrix");
  TipHistogram h(counts.rows);
  double total = 0.0;
  for (int r = 0; r < counts.rows; ++r) {
    const double* row = counts.ptr<double>(r);
    for (int c = 0; c < counts.cols; ++c) {
      const double v = row[c];
      if (!std::isfinite(v) || v < 0.0 || v != std::floor(v))
        throw std::invalid_argument("tip histogram bin (" + std::to_string(r) + ", " +
                                    std::to_string(c) + ") is not a non-negative integer count");
      total += v;
    }
  }
  counts.copyTo(h.counts_);
  h.total_ = total;
  return h;
}

bool TipHistogram::add(const cv::Point2d& uv) {
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y) || uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 ||
      uv.y > 1.0)
    return false;
  const int n = counts_.rows;
  const int c = std::min(n - 1, static_cast<int>(uv.x * n));
  const int r = std::min(n - 1, static_cast<int>(uv.y * n));
  counts_.at<double>(r, c) += 1.0;
  total_ += 1.0;
  return true;
}

void TipHistogram::merge(const TipHistogram& other) {
  if (other.bins() != bins())
    throw std::invalid_argument("cannot merge tip histograms of " + std::to_string(bins()) +
                                " and " + std::to_string(other.bins()) + " bins");
  counts_ += other.counts_;
  total_ += other.total_;
}

void KdeOptions::validate() const {
  if (!std::isfinite(bandwidth) || bandwidth > 1.0)
    throw std::invalid_argument("kde bandwidth must be <= 1 (normalised units), or <= 0 for auto");
  if (!(bandwidth_scale > 0.0) || !std::isfinite(bandwidth_scale))
    throw std::invalid_argument("kde bandwidth_scale must be > 0");
  if (!(min_bandwidth > 0.0) || min_bandwidth > 0.5)
    throw std::invalid_argument("kde min_bandwidth must be in (0, 0.5]");
}

namespace {

// Robust spread of a 1-D marginal given as bin counts over [0,1]: min(std, IQR/1.349), the
// normal-reference choice that does not blow up for a two-cluster marginal.
double robust_sigma(const std::vector<double>& marginal, double total) {
  const int n = static_cast<int>(marginal.size());
  double mean = 0.0, sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = (i + 0.5) / n;
    mean += marginal[i] * x;
    sq += marginal[i] * x * x;
  }
  mean /= total;
  const double var = std::max(0.0, sq / total - mean * mean);
  auto quantile = [&](double q) {
    const double target = q * total;
    double cum = 0.0;
    for (int i = 0; i < n; ++i) {
      if (cum + marginal[i] >= target && marginal[i] > 0.0)
        return (i + (target - cum) / marginal[i]) / n;  // linear inside the bin
      cum += marginal[i];
    }
    return 1.0;
  };
  const double iqr = quantile(0.75) - quantile(0.25);
  const double s = std::sqrt(var);
  return iqr > 0.0 ? std::min(s, iqr / 1.349) : s;
}

// Kernel weights K(out_j, bin_i) of a Gaussian with std h (normalised), rows = output samples.
cv::Mat kernel_matrix(int out_n, int bins, double h) {
  cv::Mat k(out_n, bins, CV_64FC1);
  const double inv2h2 = 1.0 / (2.0 * h * h);
  for (int j = 0; j < out_n; ++j) {
    const double x = (j + 0.5) / out_n;
    double* row = k.ptr<double>(j);
    for (int i = 0; i < bins; ++i) {
      const double d = x - (i + 0.5) / bins;
      row[i] = std::exp(-d * d * inv2h2);
    }
  }
  return k;
}

}  // namespace

DensityFit fit_density(const TipHistogram& hist, cv::Size out_size, const KdeOptions& opt) {
  opt.validate();
  if (out_size.width < 2 || out_size.height < 2)
    throw std::invalid_argument("heatmap size must be at least 2x2");
  if (hist.total() <= 0.0)
    throw std::invalid_argument("no tip positions to fit a heatmap to (zero detections)");
  const int b = hist.bins();
  std::vector<double> mu(b, 0.0), mv(b, 0.0);
  for (int r = 0; r < b; ++r) {
    const double* row = hist.counts().ptr<double>(r);
    for (int c = 0; c < b; ++c) {
      mu[c] += row[c];
      mv[r] += row[c];
    }
  }
  DensityFit fit;
  if (opt.bandwidth > 0.0) {
    fit.bandwidth_u = fit.bandwidth_v = opt.bandwidth;
  } else {
    // Normal-reference rule in d = 2: h = sigma * n^(-1/(d+4)) (Silverman's constant is 1 there).
    const double nf = std::pow(hist.total(), -1.0 / 6.0);
    fit.bandwidth_u =
        std::max(opt.min_bandwidth, opt.bandwidth_scale * robust_sigma(mu, hist.total()) * nf);
    fit.bandwidth_v =
        std::max(opt.min_bandwidth, opt.bandwidth_scale * robust_sigma(mv, hist.total()) * nf);
  }
  // Separable binned KDE: density = Kv * C * Ku^T.
  const cv::Mat kv = kernel_matrix(out_size.height, b, fit.bandwidth_v);
  const cv::Mat ku = kernel_matrix(out_size.width, b, fit.bandwidth_u);
  cv::Mat tmp, dens;
  cv::gemm(kv, hist.counts(), 1.0, cv::noArray(), 0.0, tmp);
  cv::gemm(tmp, ku, 1.0, cv::noArray(), 0.0, dens, cv::GEMM_2_T);
  double maxv = 0.0;
  cv::minMaxLoc(dens, nullptr, &maxv, nullptr, &fit.peak_px);
  if (!(maxv > 0.0)) throw std::invalid_argument("fitted density is zero everywhere");
  dens.convertTo(fit.heatmap, CV_32FC1, 1.0 / maxv);
  fit.heatmap.at<float>(fit.peak_px) = 1.0f;  // exactly max 1 despite rounding
  return fit;
}

double correlation(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.channels() != 1 || b.channels() != 1 || a.empty())
    throw std::invalid_argument("correlation: need two same-size single-channel maps");
  cv::Mat x, y;
  a.convertTo(x, CV_64F);
  b.convertTo(y, CV_64F);
  const cv::Scalar mx = cv::mean(x), my = cv::mean(y);
  x -= mx[0];
  y -= my[0];
  const double sxy = x.dot(y), sxx = x.dot(x), syy = y.dot(y);
  if (sxx <= 0.0 || syy <= 0.0) return 0.0;
  return sxy / std::sqrt(sxx * syy);
}

cv::Mat render_overlay(const cv::Mat& heatmap, const cv::Mat& rgb,
                       const std::vector<cv::Point2d>& tips_px, const std::vector<bool>& bridged,
                       double alpha) {
  if (heatmap.empty() || heatmap.channels() != 1)
    throw std::invalid_argument("render_overlay: need a single-channel heatmap");
  const cv::Size size = rgb.empty() ? heatmap.size() : rgb.size();
  cv::Mat base = rgb.empty() ? cv::Mat(size, CV_8UC3, cv::Scalar::all(0)) : rgb.clone();
  cv::Mat hm;
  cv::resize(heatmap, hm, size, 0, 0, cv::INTER_LINEAR);
  hm.convertTo(hm, CV_32F);
  cv::Mat hm8;
  hm.convertTo(hm8, CV_8U, 255.0);
  cv::Mat color_bgr, color;
  cv::applyColorMap(hm8, color_bgr, cv::COLORMAP_JET);
  cv::cvtColor(color_bgr, color, cv::COLOR_BGR2RGB);
  cv::Mat out = base.clone();
  // Blend only where the density is noticeable so the frame stays readable.
  for (int r = 0; r < size.height; ++r) {
    const float* h = hm.ptr<float>(r);
    const cv::Vec3b* c = color.ptr<cv::Vec3b>(r);
    const cv::Vec3b* s = base.ptr<cv::Vec3b>(r);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(r);
    for (int x = 0; x < size.width; ++x) {
      const double a = alpha * std::clamp((h[x] - 0.02) / 0.2, 0.0, 1.0);
      for (int k = 0; k < 3; ++k)
        o[x][k] = cv::saturate_cast<uchar>((1 - a) * s[x][k] + a * c[x][k]);
    }
  }
  const int thick = std::max(1, size.width / 400);
  for (const float level : {0.25f, 0.5f, 0.75f}) {
    cv::Mat bin = hm >= level;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(bin, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(out, contours, -1, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  }
  const int rad = std::max(2, size.width / 200);
  for (size_t i = 0; i < tips_px.size(); ++i) {
    const cv::Point p(cvRound(tips_px[i].x), cvRound(tips_px[i].y));
    const bool hollow = i < bridged.size() && bridged[i];
    cv::circle(out, p, rad, hollow ? cv::Scalar(0, 255, 255) : cv::Scalar(255, 0, 255),
               hollow ? 1 : cv::FILLED, cv::LINE_AA);
  }
  cv::Point peak;
  cv::minMaxLoc(hm, nullptr, nullptr, nullptr, &peak);
  cv::drawMarker(out, peak, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, 6 * rad, 2 * thick);
  return out;
}

cv::Mat render_figure(const cv::Mat& heatmap, const cv::Mat& rgb,
                      const std::vector<cv::Point2d>& tips_px, const std::vector<bool>& bridged,
                      const FigureLegend& legend) {
  // A small frame is drawn enlarged by a whole factor, so that the legend fits beside the scale
  // and the marks stay readable (a pixel's centre p lands on (p + 0.5) k - 0.5); the enlargement
  // stops before the frame passes kMaxFigureFrameHeight rows (a frame taller than that is drawn
  // as it is), and a frame still too narrow then stands left in a wider figure.
  const int frame_w = rgb.empty() ? heatmap.cols : rgb.cols;
  const int frame_h = rgb.empty() ? heatmap.rows : rgb.rows;
  int k = frame_w > 0 && frame_w < kMinFigureWidth ? (kMinFigureWidth + frame_w - 1) / frame_w : 1;
  k = std::max(1, std::min(k, kMaxFigureFrameHeight / std::max(1, frame_h)));
  auto enlarge = [k](cv::Point2d p) {
    return cv::Point2d((p.x + 0.5) * k - 0.5, (p.y + 0.5) * k - 0.5);
  };
  cv::Mat shown = rgb;
  std::vector<cv::Point2d> tips = tips_px, truth = legend.truth_px;
  if (k > 1) {
    if (!rgb.empty())
      cv::resize(rgb, shown, {}, k, k, cv::INTER_NEAREST);
    else
      shown = cv::Mat(heatmap.rows * k, heatmap.cols * k, CV_8UC3, cv::Scalar::all(0));
    for (cv::Point2d& p : tips) p = enlarge(p);
    for (cv::Point2d& p : truth) p = enlarge(p);
  }
  const cv::Mat frame = render_overlay(heatmap, shown, tips, bridged);
  const int w = std::max(frame.cols, kMinFigureWidth);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double fs = std::clamp(w / 1500.0, 0.3, 1.0);
  const int text = std::max(1, cvRound(fs * 1.6));
  const int line = cvRound(fs * 42);  // one text line
  const int pad = line / 3, rad = std::max(2, w / 200);
  const cv::Scalar white(255, 255, 255), dot(255, 0, 255), hollow(0, 255, 255);
  const cv::Scalar grey(200, 200, 200);
  auto cross = [&](cv::Mat& m, cv::Point p) {
    cv::circle(m, p, 2 * rad, white, std::max(1, rad / 2), cv::LINE_AA);
    cv::drawMarker(m, p, cv::Scalar(0, 255, 0), cv::MARKER_TILTED_CROSS, 3 * rad,
                   std::max(1, rad / 2), cv::LINE_AA);
  };
  long n_bridged = 0;
  for (size_t i = 0; i < tips_px.size(); ++i) n_bridged += i < bridged.size() && bridged[i];
  cv::Mat out(frame.rows + 3 * line + pad, w, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::Mat image = out(cv::Rect(0, 0, frame.cols, frame.rows));
  frame.copyTo(image);
  for (const cv::Point2d& p : truth) cross(image, cv::Point(cvRound(p.x), cvRound(p.y)));

  // The colour scale: the map's own colours, 0 to 1, the contour levels ticked.
  const int y0 = frame.rows + pad, bar_w = std::max(64, w / 3), bar_h = line / 2;
  const int x0 = pad;
  cv::putText(out, "tip density (1 = peak)", {x0, y0 + line / 2}, font, fs, white, text,
              cv::LINE_AA);
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::Mat ramp_bgr, ramp_rgb;
  cv::applyColorMap(ramp, ramp_bgr, cv::COLORMAP_JET);
  cv::cvtColor(ramp_bgr, ramp_rgb, cv::COLOR_BGR2RGB);
  const cv::Rect bar(x0, y0 + line * 3 / 4, bar_w, bar_h);
  cv::resize(ramp_rgb, out(bar), bar.size(), 0, 0, cv::INTER_NEAREST);
  for (const double level : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const int x = bar.x + cvRound(level * (bar_w - 1));
    if (level > 0.0 && level < 1.0)
      cv::line(out, {x, bar.y}, {x, bar.y + bar_h - 1}, white, std::max(1, rad / 2));
    char label[16];
    std::snprintf(label, sizeof label, "%g", level);
    int base = 0;
    const cv::Size ts = cv::getTextSize(label, font, 0.8 * fs, text, &base);
    const int tx = std::clamp(x - ts.width / 2, 0, w - ts.width);
    cv::putText(out, label, {tx, bar.y + bar_h + ts.height + pad / 2}, font, 0.8 * fs, grey, text,
                cv::LINE_AA);
  }

  // What the marks are, one line each, right of the scale.
  const int x1 = bar.x + bar_w + 3 * pad;
  int y = y0 + line / 2;
  auto entry = [&](const std::string& s) {  // smaller type where a line would not fit
    const int x = x1 + 3 * rad + pad;
    int base = 0;
    const int tw = cv::getTextSize(s, font, fs, text, &base).width;
    const double f = tw > w - pad - x ? fs * (w - pad - x) / tw : fs;
    cv::putText(out, s, {x, y}, font, f, white, text, cv::LINE_AA);
    y += line;
  };
  const int mark_dy = -line / 5;
  cv::line(out, {x1, y + mark_dy}, {x1 + 3 * rad, y + mark_dy}, white, std::max(1, rad / 2));
  entry("contours 0.25, 0.5, 0.75;  +: the peak (view target)");
  cv::circle(out, {x1 + rad, y + mark_dy}, rad, dot, cv::FILLED, cv::LINE_AA);
  if (n_bridged > 0) cv::circle(out, {x1 + 2 * rad + 2, y + mark_dy}, rad, hollow, 1, cv::LINE_AA);
  entry(legend.tips +
        (n_bridged > 0 ? " (" + std::to_string(n_bridged) + " hollow: bridged)" : ""));
  if (!legend.truth_px.empty()) {
    cross(out, {x1 + rad, y + mark_dy});
    entry(std::to_string(legend.truth_px.size()) + " " + legend.truth);
  }
  return out;
}

}  // namespace lapfov::planning
