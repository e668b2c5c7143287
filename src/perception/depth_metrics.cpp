#include "lapfov/perception/depth_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace lapfov::perception {

double median_in_mask(const cv::Mat& depth_m, const cv::Mat& mask) {
  if (depth_m.type() != CV_32FC1 || mask.type() != CV_8UC1 || depth_m.size() != mask.size())
    throw std::invalid_argument("median_in_mask: need CV_32F depth and CV_8U mask of equal size");
  std::vector<float> v;
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* d = depth_m.ptr<float>(r);
    const uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < depth_m.cols; ++c)
      if (m[c] && std::isfinite(d[c]) && d[c] > 0.0f) v.push_back(d[c]);
  }
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + k, v.end());
  if (v.size() % 2 == 1) return v[k];
  const float upper = v[k];
  const float lower = *std::max_element(v.begin(), v.begin() + k);
  return 0.5 * (static_cast<double>(lower) + upper);
}

std::vector<double> default_depth_bin_edges() {
  return {0.04, 0.08, 0.12, 0.16};
}

static DepthBinStats bin_stats(const std::vector<TipDepthSample>& s, double lo, double hi) {
  DepthBinStats b;
  b.lo_m = lo;
  b.hi_m = hi;
  b.count = static_cast<int>(s.size());
  if (s.empty()) return b;
  double sum_rel = 0, sum_rel2 = 0, sum_sq = 0, sum_abs = 0, sum_abs2 = 0;
  for (const auto& x : s) {
    const double e = x.pred_m - x.gt_m;
    const double rel = std::abs(e) / x.gt_m;
    sum_rel += rel;
    sum_rel2 += rel * rel;
    sum_sq += e * e;
    sum_abs += std::abs(e);
    sum_abs2 += e * e;
  }
  const double n = static_cast<double>(s.size());
  b.abs_rel_mean = sum_rel / n;
  b.abs_rel_std = std::sqrt(std::max(0.0, sum_rel2 / n - b.abs_rel_mean * b.abs_rel_mean));
  b.rmse_m = std::sqrt(sum_sq / n);
  const double mean_abs = sum_abs / n;
  b.abs_err_std_m = std::sqrt(std::max(0.0, sum_abs2 / n - mean_abs * mean_abs));
  return b;
}

TipDepthReport tip_depth_report(const std::vector<TipDepthSample>& samples,
                                const std::vector<double>& edges) {
  if (edges.size() < 2) throw std::invalid_argument("tip_depth_report: need at least 2 bin edges");
  for (size_t i = 1; i < edges.size(); ++i)
    if (!(edges[i] > edges[i - 1]))
      throw std::invalid_argument("tip_depth_report: bin edges must increase");
  TipDepthReport rep;
  std::vector<std::vector<TipDepthSample>> per_bin(edges.size() - 1);
  std::vector<TipDepthSample> inside;
  for (const auto& s : samples) {
    if (!std::isfinite(s.gt_m) || !std::isfinite(s.pred_m)) {
      ++rep.num_outside;
      continue;
    }
    bool placed = false;
    for (size_t b = 0; b + 1 < edges.size(); ++b) {
      const bool last = b + 2 == edges.size();
      if (s.gt_m >= edges[b] && (s.gt_m < edges[b + 1] || (last && s.gt_m <= edges[b + 1]))) {
        per_bin[b].push_back(s);
        inside.push_back(s);
        placed = true;
        break;
      }
    }
    if (!placed) ++rep.num_outside;
  }
  for (size_t b = 0; b + 1 < edges.size(); ++b)
    rep.bins.push_back(bin_stats(per_bin[b], edges[b], edges[b + 1]));
  rep.overall = bin_stats(inside, edges.front(), edges.back());
  return rep;
}

void DenseDepthAccumulator::add(const cv::Mat& pred_m, const cv::Mat& gt_m, const cv::Mat& mask) {
  if (pred_m.type() != CV_32FC1 || gt_m.type() != CV_32FC1 || pred_m.size() != gt_m.size())
    throw std::invalid_argument("DenseDepthAccumulator::add: need CV_32F maps of equal size");
  double sum_rel = 0, sum_sq = 0, good = 0;
  long n = 0;
  for (int r = 0; r < gt_m.rows; ++r) {
    const float* p = pred_m.ptr<float>(r);
    const float* g = gt_m.ptr<float>(r);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(r);
    for (int c = 0; c < gt_m.cols; ++c) {
      if (m && !m[c]) continue;
      if (!std::isfinite(g[c]) || g[c] < min_m_ || g[c] > max_m_ || !std::isfinite(p[c]) ||
          p[c] <= 0)
        continue;
      const double e = static_cast<double>(p[c]) - g[c];
      sum_rel += std::abs(e) / g[c];
      sum_sq += e * e;
      good += std::max(p[c] / g[c], g[c] / p[c]) < 1.25 ? 1.0 : 0.0;
      ++n;
    }
  }
  if (n == 0) return;
  ++frames_;
  sum_abs_rel_ += sum_rel / n;
  sum_rmse_ += std::sqrt(sum_sq / n);
  sum_delta_ += good / n;
}

DenseDepthMetrics DenseDepthAccumulator::result() const {
  DenseDepthMetrics m;
  m.frames = frames_;
  if (frames_ == 0) return m;
  m.abs_rel = sum_abs_rel_ / frames_;
  m.rmse_m = sum_rmse_ / frames_;
  m.delta_1_25 = sum_delta_ / frames_;
  return m;
}

static nlohmann::json bin_json(const DepthBinStats& b) {
  nlohmann::json j;
  j["lo_m"] = b.lo_m;
  j["hi_m"] = b.hi_m;
  j["count"] = b.count;
  j["empty"] = b.empty();
  if (b.empty()) {
    for (const char* k : {"abs_rel_mean", "abs_rel_std", "rmse_m", "abs_err_std_m"}) j[k] = nullptr;
  } else {
    j["abs_rel_mean"] = b.abs_rel_mean;
    j["abs_rel_std"] = b.abs_rel_std;
    j["rmse_m"] = b.rmse_m;
    j["abs_err_std_m"] = b.abs_err_std_m;
  }
  return j;
}

std::string depth_results_to_json(const std::vector<DepthMethodResult>& results,
                                  const std::string& extra_json) {
  nlohmann::json doc =
      extra_json.empty() ? nlohmann::json::object() : nlohmann::json::parse(extra_json);
  doc["methods"] = nlohmann::json::array();
  for (const auto& r : results) {
    nlohmann::json m;
    m["method"] = r.method;
    m["frames"] = r.frames;
    m["failures"] = r.failures;
    m["time_per_frame_s"] = r.time_per_frame_s;
    m["tip_depth"]["bins"] = nlohmann::json::array();
    for (const auto& b : r.tip.bins) m["tip_depth"]["bins"].push_back(bin_json(b));
    m["tip_depth"]["overall"] = bin_json(r.tip.overall);
    m["tip_depth"]["num_outside_bins"] = r.tip.num_outside;
    if (r.dense.frames > 0) {
      m["dense"] = {{"frames", r.dense.frames},
                    {"abs_rel", r.dense.abs_rel},
                    {"rmse_m", r.dense.rmse_m},
                    {"delta_1_25", r.dense.delta_1_25}};
    } else {
      m["dense"] = nullptr;
    }
    doc["methods"].push_back(m);
  }
  return doc.dump(2);
}

static std::string bin_row(const DepthBinStats& b) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  if (b.empty()) {
    os << "empty (0 frames) | empty | 0";
  } else {
    os << 100.0 * b.abs_rel_mean << " ± " << 100.0 * b.abs_rel_std << " | " << 1e3 * b.rmse_m
       << " ± " << 1e3 * b.abs_err_std_m << " | " << b.count;
  }
  return os.str();
}

std::string depth_results_to_markdown(const std::vector<DepthMethodResult>& results) {
  std::ostringstream os;
  os << "| Model | Depth (mm) | AbsRel (%) | RMSE (mm) | frames | Time per frame |\n";
  os << "|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    std::ostringstream t;
    t << std::fixed << std::setprecision(4) << r.time_per_frame_s << " s";
    for (size_t i = 0; i < r.tip.bins.size(); ++i) {
      const auto& b = r.tip.bins[i];
      const bool last = i + 1 == r.tip.bins.size();
      os << "| " << (i == 0 ? r.method : "") << " | Part " << i + 1 << ": [" << b.lo_m * 1e3 << ", "
         << b.hi_m * 1e3 << (last ? "]" : ")") << " | " << bin_row(b) << " | "
         << (i == 0 ? t.str() : "") << " |\n";
    }
    os << "| | Overall: [" << r.tip.overall.lo_m * 1e3 << ", " << r.tip.overall.hi_m * 1e3 << "] | "
       << bin_row(r.tip.overall) << " | |\n";
  }
  os << "\nDense depth (all GT pixels in range, per-frame mean):\n\n";
  os << "| Model | AbsRel (%) | RMSE (mm) | δ<1.25 (%) | frames | failures "
        "|\n|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    os << "| " << r.method << " | ";
    if (r.dense.frames > 0) {
      os << std::fixed << std::setprecision(2) << 100.0 * r.dense.abs_rel << " | "
         << 1e3 * r.dense.rmse_m << " | " << 100.0 * r.dense.delta_1_25 << " | " << r.dense.frames;
    } else {
      os << "n/a (no dense map) | n/a | n/a | 0";
    }
    os << " | " << r.failures << " |\n";
  }
  return os.str();
}

}  // namespace lapfov::perception
