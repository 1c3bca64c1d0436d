#include "sdk/uwbctl/report/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sdk/uwbctl/report/html_escape.h"

namespace uwb {
namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string TickLabel(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : std::min(6, int(std::ceil(-std::log10(step) - 1e-9)));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

AxisRange Sane(AxisRange r) {
  if (!std::isfinite(r.lo) || !std::isfinite(r.hi)) return {0, 1};
  if (r.hi < r.lo) std::swap(r.lo, r.hi);
  if (r.hi - r.lo < 1e-9) {
    r.lo -= 0.5;
    r.hi += 0.5;
  }
  return r;
}

}  // namespace

const char* PaletteColour(size_t i) {
  static const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                         "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};
  return kColours[i % (sizeof kColours / sizeof kColours[0])];
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> out;
  const double span = hi - lo;
  if (!(span > 0) || target < 1) return out;
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) out.push_back(v);
  return out;
}

std::vector<XY> DecimateKeepExtremes(const std::vector<XY>& points, size_t max_points) {
  if (points.size() <= max_points || max_points < 4) return points;
  const size_t buckets = max_points / 2;
  std::vector<XY> out;
  out.reserve(buckets * 2);
  for (size_t b = 0; b < buckets; ++b) {
    const size_t begin = b * points.size() / buckets, end = (b + 1) * points.size() / buckets;
    if (begin >= end) continue;
    size_t lo = begin, hi = begin;
    for (size_t i = begin; i < end; ++i) {
      if (points[i].second < points[lo].second) lo = i;
      if (points[i].second > points[hi].second) hi = i;
    }
    out.push_back(points[std::min(lo, hi)]);
    if (lo != hi) out.push_back(points[std::max(lo, hi)]);
  }
  return out;
}

SvgChart::SvgChart(std::string id, int width_px, int height_px, AxisRange x, AxisRange y, bool equal_aspect)
    : id_(std::move(id)), width_(width_px), height_(height_px), x_(Sane(x)), y_(Sane(y)) {
  if (equal_aspect) {
    const double w = width_ - left_ - right_, h = height_ - top_ - bottom_;
    const double scale = std::max((x_.hi - x_.lo) / w, (y_.hi - y_.lo) / h);  // metres per pixel
    const double cx = (x_.lo + x_.hi) / 2, cy = (y_.lo + y_.hi) / 2;
    x_ = {cx - scale * w / 2, cx + scale * w / 2};
    y_ = {cy - scale * h / 2, cy + scale * h / 2};
  }
}

double SvgChart::Px(double x) const { return left_ + (x - x_.lo) / (x_.hi - x_.lo) * (width_ - left_ - right_); }
double SvgChart::Py(double y) const {
  return height_ - bottom_ - (y - y_.lo) / (y_.hi - y_.lo) * (height_ - top_ - bottom_);
}

void SvgChart::Axes(std::string_view x_label, std::string_view y_label) {
  const double x0 = left_, x1 = width_ - right_, y0 = top_, y1 = height_ - bottom_;
  std::string& s = axes_;
  const std::vector<double> xt = NiceTicks(x_.lo, x_.hi, 8), yt = NiceTicks(y_.lo, y_.hi, 6);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double v : xt) {
    const std::string px = Num(Px(v));
    s += "<line class=\"grid\" x1=\"" + px + "\" y1=\"" + Num(y0) + "\" x2=\"" + px + "\" y2=\"" + Num(y1) + "\"/>";
    s += "<text x=\"" + px + "\" y=\"" + Num(y1 + 14) + "\" text-anchor=\"middle\">" + TickLabel(v, xstep) + "</text>";
  }
  for (double v : yt) {
    const std::string py = Num(Py(v));
    s += "<line class=\"grid\" x1=\"" + Num(x0) + "\" y1=\"" + py + "\" x2=\"" + Num(x1) + "\" y2=\"" + py + "\"/>";
    s += "<text x=\"" + Num(x0 - 4) + "\" y=\"" + Num(Py(v) + 4) + "\" text-anchor=\"end\">" + TickLabel(v, ystep) +
         "</text>";
  }
  s += "<rect class=\"frame\" x=\"" + Num(x0) + "\" y=\"" + Num(y0) + "\" width=\"" + Num(x1 - x0) + "\" height=\"" +
       Num(y1 - y0) + "\"/>";
  s += "<text x=\"" + Num((x0 + x1) / 2) + "\" y=\"" + Num(y1 + 30) + "\" text-anchor=\"middle\">" +
       HtmlEscape(x_label) + "</text>";
  s += "<text transform=\"translate(14," + Num((y0 + y1) / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
       HtmlEscape(y_label) + "</text>";
}

void SvgChart::Polyline(const std::vector<XY>& points, std::string_view color, double width_px,
                        std::string_view dash) {
  if (points.empty()) return;
  std::string& s = body_;
  s += "<polyline fill=\"none\" stroke=\"" + HtmlEscape(color) + "\" stroke-width=\"" + Num(width_px) + "\"";
  if (!dash.empty()) s += " stroke-dasharray=\"" + HtmlEscape(dash) + "\"";
  s += " points=\"";
  for (const XY& p : points) {
    if (!std::isfinite(p.first) || !std::isfinite(p.second)) continue;
    s += Num(Px(p.first));
    s += ',';
    s += Num(Py(p.second));
    s += ' ';
  }
  s += "\"/>";
}

void SvgChart::Marker(double x, double y, double radius_px, std::string_view color) {
  body_ += "<circle cx=\"" + Num(Px(x)) + "\" cy=\"" + Num(Py(y)) + "\" r=\"" + Num(radius_px) + "\" fill=\"" +
           HtmlEscape(color) + "\"/>";
}

void SvgChart::LabelledTriangle(double x, double y, std::string_view label, std::string_view color) {
  const double px = Px(x), py = Py(y);
  body_ += "<path d=\"M" + Num(px) + "," + Num(py - 6) + " L" + Num(px + 5) + "," + Num(py + 4) + " L" +
           Num(px - 5) + "," + Num(py + 4) + " Z\" fill=\"" + HtmlEscape(color) + "\"/>";
  body_ += "<text x=\"" + Num(px + 7) + "\" y=\"" + Num(py - 4) + "\">" + HtmlEscape(label) + "</text>";
}

void SvgChart::Ellipse(double cx, double cy, double a, double b, double angle_rad, std::string_view color) {
  const double sx = (width_ - left_ - right_) / (x_.hi - x_.lo), sy = (height_ - top_ - bottom_) / (y_.hi - y_.lo);
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(angle_rad)) return;
  // Screen y points down: a counter-clockwise angle in the site frame is clockwise on screen.
  const double deg = -angle_rad * 180.0 / M_PI;
  body_ += "<ellipse fill=\"none\" stroke=\"" + HtmlEscape(color) + "\" stroke-opacity=\"0.6\" rx=\"" + Num(a * sx) +
           "\" ry=\"" + Num(b * sy) + "\" transform=\"translate(" + Num(Px(cx)) + "," + Num(Py(cy)) + ") rotate(" +
           Num(deg) + ")\"/>";
}

void SvgChart::Legend(const std::vector<std::pair<std::string, std::string>>& label_color) {
  double y = top_ + 14;
  const double x = width_ - right_ - 150;
  for (const auto& [label, colour] : label_color) {
    legend_ += "<line x1=\"" + Num(x) + "\" y1=\"" + Num(y - 4) + "\" x2=\"" + Num(x + 18) + "\" y2=\"" + Num(y - 4) +
               "\" stroke=\"" + HtmlEscape(colour) + "\" stroke-width=\"2\"/>";
    legend_ += "<text x=\"" + Num(x + 22) + "\" y=\"" + Num(y) + "\">" + HtmlEscape(label) + "</text>";
    y += 15;
  }
}

void SvgChart::Note(std::string_view text) {
  note_ += "<text x=\"" + Num(left_) + "\" y=\"" + Num(height_ - 4) + "\" class=\"note\">" + HtmlEscape(text) + "</text>";
}

std::string SvgChart::Finish() {
  const double x0 = left_, y0 = top_, w = width_ - left_ - right_, h = height_ - top_ - bottom_;
  std::string s = "<svg width=\"" + std::to_string(width_) + "\" height=\"" +
                  std::to_string(height_) + "\" viewBox=\"0 0 " + std::to_string(width_) + " " +
                  std::to_string(height_) + "\" font-size=\"11\">";
  s += "<defs><clipPath id=\"" + HtmlEscape(id_) + "\"><rect x=\"" + Num(x0) + "\" y=\"" + Num(y0) + "\" width=\"" +
       Num(w) + "\" height=\"" + Num(h) + "\"/></clipPath></defs>";
  s += axes_;
  s += "<g clip-path=\"url(#" + HtmlEscape(id_) + ")\">" + body_ + "</g>";
  s += legend_;
  s += note_;
  s += "</svg>";
  return s;
}

}  // namespace uwb
