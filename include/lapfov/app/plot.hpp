#pragma once
// Minimal line plots to PNG (OpenCV drawing only), for training curves and the error-versus-time
// figure: stacked panels sharing an x axis, several named series per panel.
#include <string>
#include <vector>

namespace lapfov::app {

struct Series {
  std::string name;
  std::vector<double> x, y;
  int bgr = 0x1f77b4;  ///< colour as 0xRRGGBB
  bool dashed = false;
};

struct Panel {
  std::string ylabel;
  std::vector<Series> series;
  bool log_y = false;
  /// Optional horizontal band [lo, hi] shaded in the panel (e.g. the target depth interval).
  double band_lo = 0.0, band_hi = 0.0;
};

struct Figure {
  std::string title;
  std::string xlabel;
  std::vector<Panel> panels;
  int width_px = 960;
  int panel_height_px = 260;
};

/// Axis ticks over [lo, hi]: the multiples of a 1, 2 or 5 x 10^k step giving about `target`
/// ticks, each computed as index x step (no accumulated rounding) and exactly 0 at zero.
std::vector<double> axis_ticks(double lo, double hi, int target);
/// A tick's label: 3 significant digits; below 0.01 and from 10^4 in exponent form, 2 digits.
std::string tick_label(double v);

/// Renders the figure to `path` (PNG). Throws std::runtime_error if the file cannot be written.
void save_plot(const Figure& fig, const std::string& path);

}  // namespace lapfov::app
