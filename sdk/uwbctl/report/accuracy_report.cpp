#include "sdk/uwbctl/report/accuracy_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "sdk/uwbctl/replay/anchors_csv.h"
#include "sdk/uwbctl/report/html_escape.h"
#include "sdk/uwbctl/report/paper_reference.h"
#include "sdk/uwbctl/report/svg_chart.h"

namespace uwb {
namespace {

constexpr size_t kMaxLegendTags = 12;
constexpr size_t kMaxPointsPerLine = 1500;
constexpr size_t kEllipsesPerTag = 40;

std::string Fmt(double v, int decimals = 3) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string Cm(double metres) { return Fmt(metres * 100, 1); }

// Where a tag had no fix for a while, its lines break instead of bridging the gap: indices at which
// a new segment starts (a gap longer than 1 s and 5 times the median interval between fixes).
std::vector<size_t> SegmentStarts(const std::vector<ScoredFix>& fixes) {
  std::vector<size_t> starts{0};
  if (fixes.size() < 2) return starts;
  std::vector<int64_t> dt;
  for (size_t k = 1; k < fixes.size(); ++k) dt.push_back(fixes[k].estimate.t_ns - fixes[k - 1].estimate.t_ns);
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  const int64_t gap = std::max<int64_t>(1'000'000'000, 5 * dt[dt.size() / 2]);
  for (size_t k = 1; k < fixes.size(); ++k) {
    if (fixes[k].estimate.t_ns - fixes[k - 1].estimate.t_ns > gap) starts.push_back(k);
  }
  return starts;
}

// Draws `xy(fix)` of every fix as polylines broken at gaps, about `budget` points in all.
template <typename F>
void DrawSegments(SvgChart& chart, const std::vector<ScoredFix>& fixes, F xy, const char* colour, double width,
                  bool keep_extremes) {
  const std::vector<size_t> starts = SegmentStarts(fixes);
  for (size_t s = 0; s < starts.size(); ++s) {
    const size_t begin = starts[s], end = s + 1 < starts.size() ? starts[s + 1] : fixes.size();
    std::vector<XY> pts;
    pts.reserve(end - begin);
    for (size_t k = begin; k < end; ++k) pts.push_back(xy(fixes[k]));
    const size_t budget = std::max<size_t>(8, kMaxPointsPerLine * (end - begin) / std::max<size_t>(1, fixes.size()));
    if (keep_extremes) {
      pts = DecimateKeepExtremes(pts, budget);
    } else if (pts.size() > budget) {
      std::vector<XY> thin;
      const size_t step = (pts.size() + budget - 1) / budget;
      for (size_t k = 0; k < pts.size(); k += step) thin.push_back(pts[k]);
      thin.push_back(pts.back());
      pts = std::move(thin);
    }
    if (pts.size() == 1) {
      chart.Marker(pts[0].first, pts[0].second, 1.5, colour);
    } else {
      chart.Polyline(pts, colour, width);
    }
  }
}

int64_t FirstTime(const AccuracyReport& r) {
  int64_t t0 = std::numeric_limits<int64_t>::max();
  for (const auto& [tag, a] : r.tags) {
    if (!a.fixes.empty()) t0 = std::min(t0, a.fixes.front().estimate.t_ns);
  }
  return t0 == std::numeric_limits<int64_t>::max() ? 0 : t0;
}

std::vector<std::pair<std::string, std::string>> TagLegend(const AccuracyReport& r) {
  std::vector<std::pair<std::string, std::string>> out;
  size_t i = 0;
  for (const auto& [tag, a] : r.tags) {
    if (i == kMaxLegendTags) {
      out.emplace_back("... " + std::to_string(r.tags.size() - kMaxLegendTags) + " more", "#ffffff");
      break;
    }
    out.emplace_back(tag, PaletteColour(i++));
  }
  return out;
}

// Upper end of an error axis: the largest error, unless a few outliers would flatten the rest.
double ErrorAxisTop(const ErrorStats& all, bool* clipped) {
  const double top = all.max_m > 4 * all.p95_m && all.p95_m > 0 ? 4 * all.p95_m : all.max_m;
  *clipped = top < all.max_m;
  return top > 0 ? top * 1.05 : 1.0;
}

std::string StatsCells(const ErrorStats& s) {
  std::string out;
  for (double v : {s.rms_m, s.mean_m, s.median_m, s.p95_m, s.max_m}) out += "<td>" + (s.count ? Fmt(v) : "-") + "</td>";
  return out;
}

std::string SummaryTable(const AccuracyReport& r) {
  std::string s =
      "<table><tr><th rowspan=\"2\">tag</th><th rowspan=\"2\">fixes</th><th rowspan=\"2\">unscored</th>"
      "<th colspan=\"5\">2-D error, m</th><th colspan=\"5\">3-D error, m</th></tr><tr>";
  for (int i = 0; i < 2; ++i) s += "<th>RMSE</th><th>mean</th><th>median</th><th>p95</th><th>max</th>";
  s += "</tr>";
  const auto row = [&](const std::string& name, const TagAccuracy& a, bool all) {
    s += std::string(all ? "<tr class=\"all\">" : "<tr>") + "<td>" + HtmlEscape(name) + "</td><td>" +
         std::to_string(a.horizontal.count) + "</td><td>" + std::to_string(a.unscored) + "</td>" +
         StatsCells(a.horizontal) + StatsCells(a.spatial) + "</tr>";
  };
  for (const auto& [tag, a] : r.tags) row(tag, a, false);
  if (r.tags.size() != 1) row("(all)", r.all, true);
  return s + "</table>";
}

std::string ErrorOverTime(const AccuracyReport& r) {
  const int64_t t0 = FirstTime(r);
  double t_max = 1;
  for (const auto& [tag, a] : r.tags) {
    if (!a.fixes.empty()) t_max = std::max(t_max, double(a.fixes.back().estimate.t_ns - t0) * 1e-9);
  }
  bool clipped = false;
  SvgChart chart("err-time", 900, 300, {0, t_max}, {0, ErrorAxisTop(r.all.horizontal, &clipped)}, false);
  chart.Axes("time since the first scored fix, s", "2-D error, m");
  size_t i = 0;
  for (const auto& [tag, a] : r.tags) {
    DrawSegments(
        chart, a.fixes, [&](const ScoredFix& f) { return XY(double(f.estimate.t_ns - t0) * 1e-9, f.error_2d_m); },
        PaletteColour(i++), 1.2, /*keep_extremes=*/true);
  }
  if (r.tags.size() > 1) chart.Legend(TagLegend(r));
  if (clipped) chart.Note("error axis clipped at 4 x p95; max " + Fmt(r.all.horizontal.max_m) + " m");
  return chart.Finish();
}

std::string Cdf(const AccuracyReport& r) {
  bool clipped = false;
  SvgChart chart("err-cdf", 900, 300, {0, ErrorAxisTop(r.all.horizontal, &clipped)}, {0, 1}, false);
  chart.Axes("2-D error, m", "fraction of fixes with a smaller error");
  const auto curve = [](std::vector<double> e) {
    std::sort(e.begin(), e.end());
    std::vector<XY> pts;
    const size_t step = std::max<size_t>(1, e.size() / 600);
    for (size_t k = 0; k < e.size(); k += step) pts.emplace_back(e[k], double(k + 1) / double(e.size()));
    if (!e.empty()) pts.emplace_back(e.back(), 1.0);
    return pts;
  };
  std::vector<double> all;
  size_t i = 0;
  for (const auto& [tag, a] : r.tags) {
    std::vector<double> e;
    for (const ScoredFix& f : a.fixes) e.push_back(f.error_2d_m);
    all.insert(all.end(), e.begin(), e.end());
    if (r.tags.size() <= kMaxLegendTags) chart.Polyline(curve(e), PaletteColour(i), 1.2);
    ++i;
  }
  auto legend = r.tags.size() <= kMaxLegendTags ? TagLegend(r) : std::vector<std::pair<std::string, std::string>>{};
  if (r.tags.size() != 1) {
    chart.Polyline(curve(all), "#000000", 2.2);
    legend.emplace_back("(all)", "#000000");
  }
  chart.Legend(legend);
  if (clipped) chart.Note("error axis clipped at 4 x p95; max " + Fmt(r.all.horizontal.max_m) + " m");
  return chart.Finish();
}

std::string Trajectory(const AccuracyReportData& d, size_t* ellipses_drawn, size_t* every_out) {
  // Bounds: truth and anchors (estimates far outside are clipped, not allowed to shrink the plan).
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  const auto grow = [&](double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  };
  for (const auto& [tag, t] : d.truth) {
    if (d.accuracy.tags.count(tag) == 0) continue;
    for (const TrackPoint& p : t) grow(p.x, p.y);
  }
  for (const ReportAnchor& a : d.anchors) grow(a.x, a.y);
  if (x0 > x1) {
    x0 = y0 = 0;
    x1 = y1 = 1;
  }
  const double margin = std::max(1.0, 0.08 * std::max(x1 - x0, y1 - y0));
  SvgChart chart("plan", 900, 640, {x0 - margin, x1 + margin}, {y0 - margin, y1 + margin}, true);
  chart.Axes("x, m", "y, m");
  size_t i = 0, drawn = 0, every_max = 0;
  for (const auto& [tag, a] : d.accuracy.tags) {
    const char* colour = PaletteColour(i++);
    const auto truth_it = d.truth.find(tag);
    if (truth_it != d.truth.end()) {
      std::vector<XY> t;
      const size_t step = std::max<size_t>(1, truth_it->second.size() / kMaxPointsPerLine);
      for (size_t k = 0; k < truth_it->second.size(); k += step) t.emplace_back(truth_it->second[k].x, truth_it->second[k].y);
      t.emplace_back(truth_it->second.back().x, truth_it->second.back().y);
      chart.Polyline(t, "#444444", 1.6, "5,3");
    }
    DrawSegments(
        chart, a.fixes, [](const ScoredFix& f) { return XY(f.estimate.x, f.estimate.y); }, colour, 1.0,
        /*keep_extremes=*/false);
    const size_t every = d.ellipse_every > 0 ? d.ellipse_every : std::max<size_t>(1, a.fixes.size() / kEllipsesPerTag);
    every_max = std::max(every_max, every);
    for (size_t k = 0; k < a.fixes.size(); k += every) {
      const TrackPoint& e = a.fixes[k].estimate;
      if (!e.has_cov) continue;
      // Eigen-decomposition of the 2x2 covariance; 3-sigma semi-axes.
      const double h = (e.cov_xx + e.cov_yy) / 2, q = (e.cov_xx - e.cov_yy) / 2;
      const double root = std::sqrt(q * q + e.cov_xy * e.cov_xy);
      const double l1 = std::max(0.0, h + root), l2 = std::max(0.0, h - root);
      const double angle = 0.5 * std::atan2(2 * e.cov_xy, e.cov_xx - e.cov_yy);
      chart.Ellipse(e.x, e.y, 3 * std::sqrt(l1), 3 * std::sqrt(l2), angle, colour);
      ++drawn;
    }
  }
  for (const ReportAnchor& a : d.anchors) chart.LabelledTriangle(a.x, a.y, a.id, "#000000");
  auto legend = TagLegend(d.accuracy);
  legend.emplace_back("truth", "#444444");
  chart.Legend(legend);
  *ellipses_drawn = drawn;
  *every_out = every_max;
  return chart.Finish();
}

std::string PointsTable(const AccuracyReportData& d) {
  const StaticPointsSummary sum = SummarisePoints(d.points);
  std::string s = "<table><tr><th>tag</th><th>x, m</th><th>y, m</th><th>visits</th><th>scored</th>"
                  "<th>settling</th><th>mean, cm</th><th>sigma, cm</th><th>max, cm</th>"
                  "<th>paper mean, cm</th><th>paper sigma, cm</th></tr>";
  size_t paper_matches = 0;
  for (const PointAccuracy& p : d.points) {
    const PaperPoint* paper = FindPaperPoint(p.x, p.y);
    paper_matches += paper != nullptr;
    s += "<tr><td>" + HtmlEscape(p.tag) + "</td><td>" + Fmt(p.x, 2) + "</td><td>" + Fmt(p.y, 2) + "</td><td>" +
         std::to_string(p.dwells) + "</td><td>" + std::to_string(p.horizontal.count) + "</td><td>" +
         std::to_string(p.settling) + "</td><td>" + (p.horizontal.count ? Cm(p.horizontal.mean_m) : "-") +
         "</td><td>" + (p.horizontal.count ? Cm(p.sigma_2d_m) : "-") + "</td><td>" +
         (p.horizontal.count ? Cm(p.horizontal.max_m) : "-") + "</td><td>" + (paper ? Cm(paper->mean_m) : "") +
         "</td><td>" + (paper ? Cm(paper->sigma_m) : "") + "</td></tr>";
  }
  s += "<tr class=\"all\"><td>(" + std::to_string(sum.points) + " points)</td><td colspan=\"5\">mean of means / "
       "worst mean / worst sigma</td><td>" + Cm(sum.mean_of_means_m) + " / " + Cm(sum.max_mean_m) + "</td><td>" +
       Cm(sum.max_sigma_m) + "</td><td></td><td>" +
       (paper_matches ? Cm(PaperMeanOfMeansM()) + " (all 35)" : "") + "</td><td></td></tr>";
  return s + "</table>";
}

nlohmann::ordered_json StatsJson(const ErrorStats& s) {
  return {{"count", s.count}, {"mean_m", s.mean_m}, {"rms_m", s.rms_m}, {"median_m", s.median_m},
          {"p95_m", s.p95_m}, {"max_m", s.max_m}};
}

nlohmann::ordered_json TagJson(const TagAccuracy& a) {
  return {{"horizontal", StatsJson(a.horizontal)}, {"spatial", StatsJson(a.spatial)}, {"unscored", a.unscored}};
}

}  // namespace

Result<AccuracyReportData> LoadAccuracyReportData(const AccuracyOptions& options, const std::string& anchors_path,
                                                  const DwellOptions& dwell) {
  AccuracyReportData d;
  d.positions_path = options.positions_path;
  d.truth_path = options.truth_path;
  d.anchors_path = anchors_path;
  d.skip_s = options.skip_s;
  d.dwell = dwell;
  Result<Tracks> estimates = ReadTrackCsv(options.positions_path);
  if (!estimates.ok()) return estimates.status();
  Result<Tracks> truth = ReadTrackCsv(options.truth_path);
  if (!truth.ok()) return truth.status();
  d.truth = std::move(truth).value();
  if (!anchors_path.empty()) {
    AnchorSet set;
    CsvError error;
    if (!LoadAnchorsCsv(anchors_path, &set, &error)) return Status(StatusCode::kInvalidArgument, error.ToString());
    for (size_t i = 0; i < set.ids.size(); ++i) {
      const Vector3& p = set.table.at(uint16_t(i)).position;
      d.anchors.push_back({set.ids[i], double(p.x()), double(p.y()), double(p.z())});
    }
  }
  d.accuracy = ScoreTracks(*estimates, d.truth, options.skip_s);
  d.points = ScoreStaticPoints(d.accuracy, d.truth, dwell);
  return d;
}

std::string RenderAccuracyHtml(const AccuracyReportData& d) {
  std::string s;
  s += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + HtmlEscape(d.title) +
       "</title>\n<style>body{font-family:sans-serif;margin:1.5em;max-width:960px;color:#222}"
       "table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:2px 6px;"
       "text-align:right}th{background:#eee}tr.all td{font-weight:bold}td:first-child{text-align:left}"
       "svg{display:block;margin:0.5em 0}.grid{stroke:#e4e4e4}.frame{fill:none;stroke:#888}"
       ".note{fill:#a00}code{background:#f4f4f4}</style></head><body>\n";
  s += "<h1>" + HtmlEscape(d.title) + "</h1>\n<p>Estimates <code>" + HtmlEscape(d.positions_path) +
       "</code> against truth <code>" + HtmlEscape(d.truth_path) + "</code>";
  if (!d.anchors_path.empty()) s += ", anchors <code>" + HtmlEscape(d.anchors_path) + "</code>";
  s += ". Truth is interpolated linearly to each estimate's time; estimates outside the truth's time span "
       "are not scored";
  if (d.skip_s > 0) s += "; the first " + Fmt(d.skip_s, 1) + " s of each tag are not scored";
  s += ". Errors in metres.</p>\n<h2>Summary</h2>\n" + SummaryTable(d.accuracy);
  s += "<h2>2-D error over time</h2>\n<p>Lines break where a tag had no fix for longer than 1 s and 5 times its usual interval.</p>\n" +
       ErrorOverTime(d.accuracy);
  s += "<h2>CDF of the 2-D error</h2>\n" + Cdf(d.accuracy);
  size_t ellipses = 0, every = 0;
  const std::string plan = Trajectory(d, &ellipses, &every);
  s += "<h2>Trajectory against truth</h2>\n<p>Truth dashed, estimates solid, the 3-sigma ellipse of the "
       "horizontal covariance of " + (every == 1 ? std::string("every fix") : "every " + std::to_string(every) + "th fix") + " (" + std::to_string(ellipses) +
       " drawn)" + (d.anchors.empty() ? std::string() : ", anchors as triangles") + ".</p>\n" + plan;
  if (!d.points.empty()) {
    s += "<h2>Static points</h2>\n<p>Truth at rest for at least " + Fmt(d.dwell.min_dwell_s, 1) +
         " s counts as a point. Each point is scored from " + Fmt(d.dwell.settle_s, 1) +
         " s after every arrival until the tag leaves; the jump between points and the settling after it are "
         "not scored. Mean and sigma (sample standard deviation) of the 2-D error, as in the seed paper's "
         "static test, whose numbers are beside the points it measured (tag on the floor, 500 fixes per "
         "point; it reports 9-121 cm mean error).</p>\n" + PointsTable(d);
  }
  s += "</body></html>\n";
  return s;
}

std::string RenderAccuracyJson(const AccuracyReportData& d) {
  nlohmann::ordered_json j;
  j["format"] = "uwb-accuracy/1";
  j["inputs"] = {{"positions", d.positions_path}, {"truth", d.truth_path}, {"anchors", d.anchors_path},
                 {"skip_s", d.skip_s}, {"settle_s", d.dwell.settle_s}, {"min_dwell_s", d.dwell.min_dwell_s},
                 {"dwell_tolerance_m", d.dwell.tolerance_m}};
  nlohmann::ordered_json tags = nlohmann::ordered_json::object();
  for (const auto& [tag, a] : d.accuracy.tags) tags[tag] = TagJson(a);
  j["tags"] = std::move(tags);
  j["all"] = TagJson(d.accuracy.all);
  nlohmann::ordered_json points = nlohmann::ordered_json::array();
  for (const PointAccuracy& p : d.points) {
    nlohmann::ordered_json pj = {{"tag", p.tag}, {"x", p.x}, {"y", p.y}, {"z", p.z}, {"visits", p.dwells},
                                 {"scored", p.horizontal.count}, {"settling", p.settling},
                                 {"mean_2d_m", p.horizontal.mean_m}, {"sigma_2d_m", p.sigma_2d_m},
                                 {"max_2d_m", p.horizontal.max_m}};
    const PaperPoint* paper = FindPaperPoint(p.x, p.y);
    pj["paper"] = paper ? nlohmann::ordered_json{{"mean_2d_m", paper->mean_m}, {"sigma_2d_m", paper->sigma_m}}
                        : nlohmann::ordered_json(nullptr);
    points.push_back(std::move(pj));
  }
  j["points"] = std::move(points);
  const StaticPointsSummary sum = SummarisePoints(d.points);
  j["points_summary"] = {{"points", sum.points}, {"mean_of_means_m", sum.mean_of_means_m},
                         {"max_mean_m", sum.max_mean_m}, {"max_sigma_m", sum.max_sigma_m},
                         {"paper_mean_of_means_m", PaperMeanOfMeansM()}};
  // Invalid UTF-8 in an id must not make dump() throw.
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

Status WriteAccuracyReport(const std::string& dir, const AccuracyReportData& data) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status(StatusCode::kInvalidArgument, dir + ": cannot create directory: " + ec.message());
  const std::pair<const char*, std::string> files[] = {{"index.html", RenderAccuracyHtml(data)},
                                                        {"accuracy.json", RenderAccuracyJson(data)}};
  for (const auto& [name, text] : files) {
    const std::string path = (fs::path(dir) / name).string();
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) return Status(StatusCode::kInvalidArgument, path + ": cannot write");
  }
  return Status::Ok();
}

}  // namespace uwb
