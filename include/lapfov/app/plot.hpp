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

/// Renders the figure to `path` (PNG). Throws std::runtime_error if the file cannot be written.
void save_plot(const Figure& fig, const std::string& path);

}  // namespace lapfov::app
