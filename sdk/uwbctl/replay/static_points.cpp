#include "sdk/uwbctl/replay/static_points.h"

#include <algorithm>
#include <cmath>

namespace uwb {
namespace {

double Distance3(const TrackPoint& a, const TrackPoint& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

std::vector<Dwell> DetectDwells(const std::vector<TrackPoint>& truth, const DwellOptions& options) {
  std::vector<Dwell> out;
  const auto min_ns = static_cast<int64_t>(options.min_dwell_s * 1e9);
  size_t first = 0;
  while (first < truth.size()) {
    size_t last = first;
    while (last + 1 < truth.size() && Distance3(truth[last + 1], truth[first]) <= options.tolerance_m) ++last;
    if (truth[last].t_ns - truth[first].t_ns >= min_ns) {
      out.push_back(Dwell{truth[first].t_ns, truth[last].t_ns, truth[first].x, truth[first].y, truth[first].z});
    }
    first = last + 1;
  }
  return out;
}

std::vector<PointAccuracy> ScoreStaticPoints(const AccuracyReport& report, const Tracks& truth,
                                             const DwellOptions& options) {
  std::vector<PointAccuracy> out;
  const auto settle_ns = static_cast<int64_t>(options.settle_s * 1e9);
  for (const auto& [tag, acc] : report.tags) {
    const auto truth_it = truth.find(tag);
    if (truth_it == truth.end()) continue;
    const std::vector<Dwell> dwells = DetectDwells(truth_it->second, options);
    if (dwells.empty()) continue;
    // Points of this tag, and the dwell -> point map.
    const size_t base = out.size();
    std::vector<size_t> point_of(dwells.size());
    for (size_t d = 0; d < dwells.size(); ++d) {
      size_t p = base;
      for (; p < out.size(); ++p) {
        if (std::hypot(out[p].x - dwells[d].x, out[p].y - dwells[d].y) <= options.tolerance_m &&
            std::abs(out[p].z - dwells[d].z) <= options.tolerance_m) {
          break;
        }
      }
      if (p == out.size()) {
        PointAccuracy pa;
        pa.tag = tag;
        pa.x = dwells[d].x;
        pa.y = dwells[d].y;
        pa.z = dwells[d].z;
        out.push_back(pa);
      }
      ++out[p].dwells;
      point_of[d] = p;
    }
    std::vector<std::vector<double>> errors(out.size() - base);
    // Fixes and dwells are both in time order: walk them together.
    size_t d = 0;
    for (const ScoredFix& f : acc.fixes) {
      const int64_t t = f.estimate.t_ns;
      while (d < dwells.size() && dwells[d].end_ns < t) ++d;
      if (d == dwells.size()) break;
      if (t < dwells[d].start_ns) continue;  // between points
      if (t < dwells[d].start_ns + settle_ns) {
        ++out[point_of[d]].settling;
        continue;
      }
      errors[point_of[d] - base].push_back(f.error_2d_m);
    }
    for (size_t i = 0; i < errors.size(); ++i) {
      PointAccuracy& pa = out[base + i];
      std::vector<double>& e = errors[i];
      double var = 0;
      if (e.size() >= 2) {
        double mean = 0;
        for (double v : e) mean += v;
        mean /= double(e.size());
        for (double v : e) var += (v - mean) * (v - mean);
        var /= double(e.size() - 1);
      }
      pa.sigma_2d_m = std::sqrt(var);
      pa.horizontal = SummariseErrors(&e);
    }
  }
  return out;
}

StaticPointsSummary SummarisePoints(const std::vector<PointAccuracy>& points) {
  StaticPointsSummary s;
  double sum = 0;
  for (const PointAccuracy& p : points) {
    if (p.horizontal.count == 0) continue;
    ++s.points;
    sum += p.horizontal.mean_m;
    s.max_mean_m = std::max(s.max_mean_m, p.horizontal.mean_m);
    s.max_sigma_m = std::max(s.max_sigma_m, p.sigma_2d_m);
  }
  if (s.points > 0) s.mean_of_means_m = sum / double(s.points);
  return s;
}

}  // namespace uwb
