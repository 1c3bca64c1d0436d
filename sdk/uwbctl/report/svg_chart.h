// SvgChart: a small inline-SVG plot (axes with ticks and grid, polylines, markers, ellipses, a
// legend) for the accuracy report. Data coordinates are in the caller's units (metres, seconds);
// everything outside the plot area is clipped. All text is escaped (html_escape.h).
// Host-only. Thread-safety: none (one chart per thread).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace uwb {

struct AxisRange {
  double lo = 0, hi = 1;
};

using XY = std::pair<double, double>;

class SvgChart {
 public:
  // `id` names the SVG's clip path (unique per page, [a-z0-9-]). With `equal_aspect` one metre on x
  // is as long as one on y (site plans): the ranges are widened to fit the plot area.
  SvgChart(std::string id, int width_px, int height_px, AxisRange x, AxisRange y, bool equal_aspect);

  void Axes(std::string_view x_label, std::string_view y_label);
  void Polyline(const std::vector<XY>& points, std::string_view color, double width_px,
                std::string_view dash = "");
  // Filled circle (radius in pixels).
  void Marker(double x, double y, double radius_px, std::string_view color);
  // Triangle marker with a label beside it.
  void LabelledTriangle(double x, double y, std::string_view label, std::string_view color);
  // Ellipse with semi-axes a, b (data units) and the a axis at `angle_rad` from +x (counter-clockwise).
  void Ellipse(double cx, double cy, double a, double b, double angle_rad, std::string_view color);
  void Legend(const std::vector<std::pair<std::string, std::string>>& label_color);
  void Note(std::string_view text);  // a line under the plot area

  std::string Finish();

  const AxisRange& x() const { return x_; }
  const AxisRange& y() const { return y_; }

 private:
  double Px(double x) const;
  double Py(double y) const;

  std::string id_;
  int width_, height_;
  int left_ = 60, right_ = 16, top_ = 12, bottom_ = 44;
  AxisRange x_, y_;
  std::string axes_, body_, legend_, note_;
};

// Ticks at 1, 2 or 5 times a power of ten, about `target` of them within [lo, hi].
std::vector<double> NiceTicks(double lo, double hi, int target);
// At most `max_points` points keeping, for each run of consecutive points, the lowest and highest y
// (so spikes stay visible); the input is returned when it is short enough.
std::vector<XY> DecimateKeepExtremes(const std::vector<XY>& points, size_t max_points);
// The i-th colour of a fixed palette (cycles).
const char* PaletteColour(size_t i);

}  // namespace uwb
