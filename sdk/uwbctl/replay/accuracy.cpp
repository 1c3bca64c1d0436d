#include "sdk/uwbctl/replay/accuracy.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "sdk/csv/csv_reader.h"

namespace uwb {
namespace {

enum Col : size_t { kT = 0, kTag, kX, kY, kZ, kCovXx, kCovXy, kCovYy };
constexpr std::array<CsvColumn, 8> kCols{{{"t_ns", true},
                                          {"tag", true},
                                          {"x", true},
                                          {"y", true},
                                          {"z", true},
                                          {"cov_xx", false},
                                          {"cov_xy", false},
                                          {"cov_yy", false}}};

Status CsvFailure(const CsvError& e) { return Status(StatusCode::kInvalidArgument, e.ToString()); }

}  // namespace

Result<Tracks> ReadTrackCsv(const std::string& path) {
  CsvReader reader;
  CsvOptions options;
  options.unknown_columns = UnknownColumns::kIgnore;
  if (!reader.Open(path, kCols, options)) return CsvFailure(reader.error());
  const bool with_cov = reader.Has(kCovXx) && reader.Has(kCovXy) && reader.Has(kCovYy);
  Tracks out;
  while (reader.Next()) {
    TrackPoint p;
    if (!reader.GetInt64(kT, &p.t_ns) || !reader.GetDouble(kX, &p.x) || !reader.GetDouble(kY, &p.y) ||
        !reader.GetDouble(kZ, &p.z)) {
      return CsvFailure(reader.error());
    }
    if (with_cov) {
      if (!reader.GetDouble(kCovXx, &p.cov_xx) || !reader.GetDouble(kCovXy, &p.cov_xy) ||
          !reader.GetDouble(kCovYy, &p.cov_yy)) {
        return CsvFailure(reader.error());
      }
      p.has_cov = true;
    }
    auto& track = out[std::string(reader.Field(kTag))];
    if (!track.empty() && p.t_ns < track.back().t_ns) {
      return CsvFailure(reader.Fail(kT, "time goes backwards for this tag"));
    }
    track.push_back(p);
  }
  if (reader.has_error()) return CsvFailure(reader.error());
  return out;
}

std::optional<TrackPoint> TruthAt(const std::vector<TrackPoint>& truth, int64_t t) {
  if (truth.empty() || t < truth.front().t_ns || t > truth.back().t_ns) return std::nullopt;
  auto it = std::lower_bound(truth.begin(), truth.end(), t, [](const TrackPoint& p, int64_t v) { return p.t_ns < v; });
  if (it->t_ns == t || it == truth.begin()) return *it;
  const TrackPoint& b = *it;
  const TrackPoint& a = *(it - 1);
  const double f = double(t - a.t_ns) / double(b.t_ns - a.t_ns);
  TrackPoint out;
  out.t_ns = t;
  out.x = a.x + f * (b.x - a.x);
  out.y = a.y + f * (b.y - a.y);
  out.z = a.z + f * (b.z - a.z);
  return out;
}

ErrorStats SummariseErrors(std::vector<double>* errors) {
  ErrorStats s;
  s.count = errors->size();
  if (errors->empty()) return s;
  std::sort(errors->begin(), errors->end());
  double sum = 0, sum_sq = 0;
  for (double e : *errors) {
    sum += e;
    sum_sq += e * e;
  }
  const auto at = [&](double q) {
    const size_t i = static_cast<size_t>(std::ceil(q * double(errors->size()))) - 1;
    return (*errors)[std::min(i, errors->size() - 1)];
  };
  s.mean_m = sum / double(s.count);
  s.rms_m = std::sqrt(sum_sq / double(s.count));
  s.median_m = at(0.5);
  s.p95_m = at(0.95);
  s.max_m = errors->back();
  return s;
}

AccuracyReport ScoreTracks(const Tracks& estimates, const Tracks& truth, double skip_s) {
  AccuracyReport report;
  std::vector<double> all_h, all_s;
  for (const auto& [tag, track] : estimates) {
    TagAccuracy& acc = report.tags[tag];
    const auto truth_it = truth.find(tag);
    std::vector<double> h, s;
    const int64_t start = track.empty() ? 0 : track.front().t_ns + static_cast<int64_t>(skip_s * 1e9);
    for (const TrackPoint& p : track) {
      if (p.t_ns < start) continue;
      const std::optional<TrackPoint> t =
          truth_it == truth.end() ? std::nullopt : TruthAt(truth_it->second, p.t_ns);
      if (!t) {
        ++acc.unscored;
        continue;
      }
      const double dx = p.x - t->x, dy = p.y - t->y, dz = p.z - t->z;
      ScoredFix fix{p, *t, std::hypot(dx, dy), std::sqrt(dx * dx + dy * dy + dz * dz)};
      h.push_back(fix.error_2d_m);
      s.push_back(fix.error_3d_m);
      acc.fixes.push_back(fix);
    }
    all_h.insert(all_h.end(), h.begin(), h.end());
    all_s.insert(all_s.end(), s.begin(), s.end());
    report.all.unscored += acc.unscored;
    acc.horizontal = SummariseErrors(&h);
    acc.spatial = SummariseErrors(&s);
  }
  report.all.horizontal = SummariseErrors(&all_h);
  report.all.spatial = SummariseErrors(&all_s);
  return report;
}

Result<AccuracyReport> ComputeAccuracy(const AccuracyOptions& options) {
  Result<Tracks> estimates = ReadTrackCsv(options.positions_path);
  if (!estimates.ok()) return estimates.status();
  Result<Tracks> truth = ReadTrackCsv(options.truth_path);
  if (!truth.ok()) return truth.status();
  return ScoreTracks(*estimates, *truth, options.skip_s);
}

}  // namespace uwb
