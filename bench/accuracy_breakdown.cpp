#include "bench/accuracy_breakdown.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <vector>

namespace uwb::bench {
namespace {

constexpr int64_t kSecondNs = 1'000'000'000;

// Truth position at t_ns, linearly interpolated (clamped at the ends). REQUIRES: !rows.empty().
void TruthAt(const std::vector<TrackPoint>& rows, int64_t t_ns, double* x, double* y) {
  const auto it = std::lower_bound(rows.begin(), rows.end(), t_ns,
                                   [](const TrackPoint& p, int64_t t) { return p.t_ns < t; });
  if (it == rows.begin()) {
    *x = rows.front().x;
    *y = rows.front().y;
    return;
  }
  if (it == rows.end()) {
    *x = rows.back().x;
    *y = rows.back().y;
    return;
  }
  const TrackPoint& a = *(it - 1);
  const TrackPoint& b = *it;
  const double f = b.t_ns > a.t_ns ? double(t_ns - a.t_ns) / double(b.t_ns - a.t_ns) : 0.0;
  *x = a.x + f * (b.x - a.x);
  *y = a.y + f * (b.y - a.y);
}

}  // namespace

void ErrorBreakdown::Merge(const ErrorBreakdown& other) {
  for (int h = 0; h < kHeardClasses; ++h) {
    for (int m = 0; m < 2; ++m) {
      cells[h][m].fixes += other.cells[h][m].fixes;
      cells[h][m].sum_sq_m2 += other.cells[h][m].sum_sq_m2;
    }
  }
}

uint64_t ErrorBreakdown::fixes() const {
  uint64_t n = 0;
  for (const auto& row : cells) n += row[0].fixes + row[1].fixes;
  return n;
}

double ErrorBreakdown::sum_sq_m2() const {
  double s = 0;
  for (const auto& row : cells) s += row[0].sum_sq_m2 + row[1].sum_sq_m2;
  return s;
}

ErrorBreakdown BreakDownErrors(const AccuracyReport& report, const RangeLog& log, const Tracks& truth,
                               double still_speed_mps) {
  ErrorBreakdown out;
  for (const auto& [tag, acc] : report.tags) {
    const auto rows_it = log.tags.find(tag);
    const auto truth_it = truth.find(tag);
    for (const ScoredFix& f : acc.fixes) {
      const int64_t t = f.estimate.t_ns;
      size_t heard = 0;
      if (rows_it != log.tags.end()) {
        const std::vector<RangeRow>& rows = rows_it->second;
        // Rows are in file order, which is time order for a tag.
        auto lo = std::lower_bound(rows.begin(), rows.end(), t - kSecondNs + 1,
                                   [](const RangeRow& r, int64_t v) { return r.t_ns < v; });
        std::set<uint16_t> anchors;
        for (auto it = lo; it != rows.end() && it->t_ns <= t; ++it) anchors.insert(it->anchor);
        heard = anchors.size();
      }
      bool moving = false;
      if (truth_it != truth.end() && !truth_it->second.empty()) {
        double x0, y0, x1, y1;
        TruthAt(truth_it->second, t - kSecondNs / 2, &x0, &y0);
        TruthAt(truth_it->second, t + kSecondNs / 2, &x1, &y1);
        moving = std::hypot(x1 - x0, y1 - y0) > still_speed_mps;  // metres over one second
      }
      const int h = heard < 3 ? int(heard) : 3;
      ErrorBreakdown::Cell& c = out.cells[h][moving ? 1 : 0];
      ++c.fixes;
      c.sum_sq_m2 += f.error_2d_m * f.error_2d_m;
    }
  }
  return out;
}

std::string FormatBreakdown(const ErrorBreakdown& b, const std::string& indent) {
  std::string out;
  const double total = b.sum_sq_m2();
  for (int h = 0; h < ErrorBreakdown::kHeardClasses; ++h) {
    for (int m = 0; m < 2; ++m) {
      const ErrorBreakdown::Cell& c = b.cells[h][m];
      if (c.fixes == 0) continue;
      char line[160];
      std::snprintf(line, sizeof line, "%sheard %d%s %-6s: %6llu fixes, rmse %.3f m, %3.0f %% of the squared error\n",
                    indent.c_str(), h, h == 3 ? "+" : " ", m ? "moving" : "still",
                    static_cast<unsigned long long>(c.fixes), std::sqrt(c.sum_sq_m2 / double(c.fixes)),
                    total > 0 ? 100.0 * c.sum_sq_m2 / total : 0.0);
      out += line;
    }
  }
  return out;
}

}  // namespace uwb::bench
