#pragma once
// The paper's "domain knowledge" (§II-B.1): a frequency heatmap of where surgeons keep the
// instrument tip, learned from unlabeled videos. Tip positions are accumulated in normalised image
// coordinates into a fine histogram (the sufficient statistic: partial results from many videos
// merge by addition, exactly), and a Gaussian kernel density estimate is fitted to it at the end.
//
//   lapfov::planning::TipHistogram hist(256);
//   hist.add(lapfov::planning::normalise_px(tip_px, frame.size()));
//   ...
//   hist.merge(other_job);                                   // another video, another machine
//   auto fit = lapfov::planning::fit_density(hist, {854, 480}, {});
//   // fit.heatmap: CV_32FC1 480x854, max 1; fit.peak_px: the most frequent tip position
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lapfov::planning {

/// Pixel (x right, y down, pixel centres at integers) -> normalised coordinates in [0,1]^2:
/// u = (x + 0.5) / width, v = (y + 0.5) / height. Videos of different resolutions (same framing)
/// then share one coordinate system.
inline cv::Point2d normalise_px(const cv::Point2d& px, cv::Size image) {
  return {(px.x + 0.5) / image.width, (px.y + 0.5) / image.height};
}
inline cv::Point2d denormalise_uv(const cv::Point2d& uv, cv::Size image) {
  return {uv.x * image.width - 0.5, uv.y * image.height - 0.5};
}

/// Counts of tip positions on a bins x bins grid over [0,1]^2 (row = v, column = u). Counts are
/// integers held in doubles, so merging in any order gives bit-identical sums.
class TipHistogram {
 public:
  explicit TipHistogram(int bins = 256);
  /// Adopts stored counts (CV_64FC1, square, finite, non-negative integers). Throws
  /// std::invalid_argument naming what is wrong.
  static TipHistogram from_counts(const cv::Mat& counts);

  /// Adds one position; returns false (and adds nothing) when uv is non-finite or outside [0,1]^2.
  bool add(const cv::Point2d& uv);
  /// Adds `other`'s counts; throws std::invalid_argument when the bin counts differ.
  void merge(const TipHistogram& other);

  int bins() const { return counts_.rows; }
  double total() const { return total_; }
  const cv::Mat& counts() const { return counts_; }

 private:
  cv::Mat counts_;
  double total_ = 0.0;
};

struct KdeOptions {
  /// Kernel standard deviation in normalised units (the same on u and v), or <= 0 for the
  /// normal-reference rule per axis: h = min(std, IQR/1.349) * n^(-1/6) (Silverman/Scott for
  /// d = 2), multiplied by `bandwidth_scale`.
  double bandwidth = 0.0;
  double bandwidth_scale = 1.0;
  /// Floor on the data-driven bandwidth: a handful of frames of a still tool would otherwise
  /// give a near-delta "density".
  double min_bandwidth = 0.01;
  void validate() const;  ///< throws std::invalid_argument
};

struct DensityFit {
  cv::Mat heatmap;                              ///< CV_32FC1 at the requested size, max exactly 1
  double bandwidth_u = 0.0, bandwidth_v = 0.0;  ///< used, normalised units
  cv::Point peak_px;                            ///< argmax of the heatmap
};

/// Kernel density estimate of the histogram's positions, evaluated at every output pixel centre
/// (the binned KDE: each bin's count sits at the bin centre), normalised to max 1. Deterministic:
/// equal histograms give bit-identical maps. Throws std::invalid_argument for an empty histogram
/// (no detections) or a bad size.
DensityFit fit_density(const TipHistogram& hist, cv::Size out_size, const KdeOptions& opt);

/// Pearson correlation of two same-size single-channel maps (float or double).
double correlation(const cv::Mat& a, const cv::Mat& b);

/// Heatmap over a frame for people: `rgb` (CV_8UC3 RGB, may be empty -> black) blended with a
/// colour map of `heatmap` (resized to the frame), contours at 0.25/0.5/0.75, the peak marked, and
/// the given tip positions (pixels of the frame) drawn as dots; `bridged` marks dots from the
/// tracker (drawn hollow). Returns RGB.
cv::Mat render_overlay(const cv::Mat& heatmap, const cv::Mat& rgb,
                       const std::vector<cv::Point2d>& tips_px = {},
                       const std::vector<bool>& bridged = {}, double alpha = 0.55);

/// What a heatmap figure's legend names beside the colour scale, the contours and the peak.
struct FigureLegend {
  std::string tips;                   ///< the dots, e.g. "162 tips: every instrument's distal tip"
  std::vector<cv::Point2d> truth_px;  ///< annotated positions, drawn as white-ringed crosses
  std::string truth = "annotated tips";  ///< what they are
};

/// render_overlay's figure with `legend.truth_px` marked and a legend strip below the frame: the
/// colour scale (density, 1 = peak) with the contour levels, the peak marker, the dots (filled:
/// segmenter, hollow: tracker, counted) and the annotated positions. Returns RGB, the frame's
/// width and taller than it by the strip; the frame part is render_overlay's but for the markers.
/// A frame narrower than kMinFigureWidth is drawn enlarged k = ceil(kMinFigureWidth / width)
/// times (nearest neighbour; tip and annotated positions scaled with it): the figure is then k
/// times the frame's width, its frame part render_overlay's of the enlarged frame. k stops where
/// the enlarged frame would pass kMaxFigureFrameHeight rows (a tall narrow frame); a frame still
/// narrower than kMinFigureWidth then stands at the left of a kMinFigureWidth-wide figure.
constexpr int kMinFigureWidth = 480;
constexpr int kMaxFigureFrameHeight = 4096;
cv::Mat render_figure(const cv::Mat& heatmap, const cv::Mat& rgb,
                      const std::vector<cv::Point2d>& tips_px, const std::vector<bool>& bridged,
                      const FigureLegend& legend);

}  // namespace lapfov::planning
