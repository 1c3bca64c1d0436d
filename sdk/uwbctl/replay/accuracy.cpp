#include "sdk/uwbctl/replay/accuracy.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "sdk/csv/csv_reader.h"

namespace uwb {
namespace {

struct Point {
  int64_t t_ns;
  double x, y, z;
};

enum Col : size_t { kT = 0, kTag, kX, kY, kZ };
constexpr std::array<CsvColumn, 5> kCols{{{"t_ns", true}, {"tag", true}, {"x", true}, {"y", true}, {"z", true}}};

// Reads t_ns,tag,x,y,z of every row (other columns ignored) grouped by tag in file order.
bool ReadTrack(const std::string& path, std::map<std::string, std::vector<Point>>* out, std::string* error) {
  CsvReader reader;
  CsvOptions options;
  options.unknown_columns = UnknownColumns::kIgnore;
  if (!reader.Open(path, kCols, options)) {
    *error = reader.error().ToString();
    return false;
  }
  while (reader.Next()) {
    Point p{};
    if (!reader.GetInt64(kT, &p.t_ns) || !reader.GetDouble(kX, &p.x) || !reader.GetDouble(kY, &p.y) ||
        !reader.GetDouble(kZ, &p.z)) {
      *error = reader.error().ToString();
      return false;
    }
    auto& track = (*out)[std::string(reader.Field(kTag))];
    if (!track.empty() && p.t_ns < track.back().t_ns) {
      *error = reader.Fail(kT, "time goes backwards for this tag").ToString();
      return false;
    }
    track.push_back(p);
  }
  if (reader.has_error()) {
    *error = reader.error().ToString();
    return false;
  }
  return true;
}

// Truth at t by linear interpolation; false outside the truth's span.
bool TruthAt(const std::vector<Point>& truth, int64_t t, Point* out) {
  if (truth.empty() || t < truth.front().t_ns || t > truth.back().t_ns) return false;
  auto it = std::lower_bound(truth.begin(), truth.end(), t, [](const Point& p, int64_t v) { return p.t_ns < v; });
  if (it->t_ns == t || it == truth.begin()) {
    *out = *it;
    return true;
  }
  const Point& b = *it;
  const Point& a = *(it - 1);
  const double f = double(t - a.t_ns) / double(b.t_ns - a.t_ns);
  *out = {t, a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.z + f * (b.z - a.z)};
  return true;
}

}  // namespace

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

bool ComputeAccuracy(const AccuracyOptions& options, AccuracyReport* report, std::string* error) {
  std::map<std::string, std::vector<Point>> estimates, truth;
  if (!ReadTrack(options.positions_path, &estimates, error)) return false;
  if (!ReadTrack(options.truth_path, &truth, error)) return false;
  std::vector<double> all_h, all_s;
  *report = AccuracyReport{};
  for (const auto& [tag, track] : estimates) {
    TagAccuracy& acc = report->tags[tag];
    const auto truth_it = truth.find(tag);
    std::vector<double> h, s;
    const int64_t start = track.empty() ? 0 : track.front().t_ns + static_cast<int64_t>(options.skip_s * 1e9);
    for (const Point& p : track) {
      Point t{};
      if (p.t_ns < start) continue;
      if (truth_it == truth.end() || !TruthAt(truth_it->second, p.t_ns, &t)) {
        ++acc.unscored;
        continue;
      }
      const double dx = p.x - t.x, dy = p.y - t.y, dz = p.z - t.z;
      h.push_back(std::hypot(dx, dy));
      s.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    all_h.insert(all_h.end(), h.begin(), h.end());
    all_s.insert(all_s.end(), s.begin(), s.end());
    report->all.unscored += acc.unscored;
    acc.horizontal = SummariseErrors(&h);
    acc.spatial = SummariseErrors(&s);
  }
  report->all.horizontal = SummariseErrors(&all_h);
  report->all.spatial = SummariseErrors(&all_s);
  return true;
}

}  // namespace uwb
