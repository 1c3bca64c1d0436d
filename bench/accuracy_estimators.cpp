#include "bench/accuracy_estimators.h"
#include "daemon/estimation/window/window_estimator.h"

#include <array>
#include <cmath>
#include <limits>
#include <memory>

#include "bench/legacy/tag_tracker.h"
#include "sdk/uwbctl/replay/replay.h"
#include "core/estimation/tag_tracker.h"
#include "core/geometry/multilateration.h"
#include "sdk/csv/csv_reader.h"

namespace uwb::bench {
namespace {

using namespace ranges_csv;  // NOLINT: the column indices


Status Csv(const CsvError& e) { return Status(StatusCode::kInvalidArgument, e.ToString()); }

FilterSettings SettingsFor(const EstimatorSettings& s, const std::string& tag) {
  FilterSettings f = s.filter;
  const auto it = s.fixed_height_m.find(tag);
  if (it != s.fixed_height_m.end()) {
    f.mode = FilterMode::kFixedHeight;
    f.fixed_height_m = Scalar(it->second);
  }
  return f;
}

template <typename State>
TrackPoint PointOf(int64_t t_ns, const State& st) {
  TrackPoint p;
  p.t_ns = t_ns;
  p.x = double(st.position.x());
  p.y = double(st.position.y());
  p.z = double(st.position.z());
  p.has_cov = true;
  p.cov_xx = double(st.position_covariance(0, 0));
  p.cov_xy = double(st.position_covariance(0, 1));
  p.cov_yy = double(st.position_covariance(1, 1));
  return p;
}

// One tracker per tag fed epoch by epoch (the rows of a tag sharing t_ns, through UpdateBatch(), which
// for the EKFs is Update() range by range); after each epoch the state is recorded when the tracker
// has a fix, as sdk/uwbctl/replay does. Any tracker with TagTracker's interface fits.
template <typename Tracker, typename Observation, typename Status_, typename Result_>
EstimatorRun RunTracker(const RangeLog& log, const EstimatorSettings& settings) {
  EstimatorRun run;
  std::vector<Observation> obs;
  std::vector<Status_> statuses;
  for (const auto& [tag, rows] : log.tags) {
    auto tracker = std::make_unique<Tracker>(&log.anchors.table, SettingsFor(settings, tag));
    if constexpr (requires { tracker->SetBounds(settings.bounds); }) {
      if (const Status st = tracker->SetBounds(settings.bounds); !st.ok()) std::abort();  // validated by the caller
    }
    std::vector<TrackPoint>& out = run.tracks[tag];
    size_t begin = 0;
    while (begin < rows.size()) {
      obs.clear();
      size_t end = begin;
      for (; end < rows.size() && rows[end].t_ns == rows[begin].t_ns; ++end) {
        Observation o;
        o.t_ns = rows[end].t_ns;
        o.anchor_index = rows[end].anchor;
        o.range_m = Scalar(rows[end].range_m);
        o.rx_minus_fp_db = Scalar(rows[end].rx_minus_fp_db);
        obs.push_back(o);
      }
      statuses.resize(obs.size());
      tracker->UpdateBatch(obs.data(), obs.size(), statuses.data());
      for (const Status_& st : statuses) run.gate_rejected += st.result == Result_::kRejectedGate;
      run.ranges += obs.size();
      ++run.epochs;
      if (tracker->has_fix()) out.push_back(PointOf(rows[begin].t_ns, tracker->state()));
      begin = end;
    }
  }
  return run;
}

EstimatorRun RunLeastSquares(const RangeLog& log, const EstimatorSettings& settings) {
  EstimatorRun run;
  std::array<Vector3, kMaxAnchors> anchors;
  std::array<Scalar, kMaxAnchors> ranges;
  for (const auto& [tag, rows] : log.tags) {
    const FilterSettings f = SettingsFor(settings, tag);
    MultilaterationOptions options;
    options.fixed_height_mode = f.mode == FilterMode::kFixedHeight;
    options.fixed_height = f.fixed_height_m;
    std::vector<TrackPoint>& out = run.tracks[tag];
    size_t begin = 0;
    while (begin < rows.size()) {
      size_t end = begin;
      size_t n = 0;
      while (end < rows.size() && rows[end].t_ns == rows[begin].t_ns) {
        const RangeRow& r = rows[end++];
        ++run.ranges;
        if (n == kMaxAnchors || !std::isfinite(r.range_m)) continue;
        const Anchor& a = log.anchors.table.at(r.anchor);
        anchors[n] = a.position;
        ranges[n] = Scalar(r.range_m) - (f.use_anchor_bias ? a.range_bias_m : Scalar(0));
        ++n;
      }
      ++run.epochs;
      MultilaterationInput input;
      input.anchor_positions = anchors.data();
      input.ranges_m = ranges.data();
      input.count = n;
      input.default_sigma_m = f.range_sigma_m;
      const Result<MultilaterationSolution> sol = Multilaterate(input, options);
      if (sol.ok()) {
        struct {
          Vector3 position;
          Matrix3 position_covariance;
        } st{sol->position, sol->covariance};
        out.push_back(PointOf(rows[begin].t_ns, st));
      }
      begin = end;
    }
  }
  return run;
}

// The gateway's sliding-window robust estimator (daemon/estimation/window/window_estimator.h), as
// `uwbctl replay --estimator window` runs it: causal, the estimate at the head of the window.
constexpr bool kWindowEstimatorAvailable = true;
EstimatorRun RunWindow(const RangeLog& log, const EstimatorSettings& settings) {
  return RunTracker<WindowTracker, RangeObservation, MeasurementStatus, MeasurementResult>(log, settings);
}

}  // namespace

Result<RangeLog> LoadRangeLog(const std::string& anchors_path, const std::string& ranges_path,
                              bool drop_diagnostics) {
  RangeLog log;
  CsvError error;
  if (!LoadAnchorsCsv(anchors_path, &log.anchors, &error)) return Csv(error);
  CsvReader r;
  if (!r.Open(ranges_path, kRangesSchema)) return Csv(r.error());
  while (r.Next()) {
    RangeRow row;
    if (!r.GetInt64(kT, &row.t_ns) || !r.GetDouble(kRange, &row.range_m)) return Csv(r.error());
    row.anchor = log.anchors.Find(r.Field(kAnchor));
    if (row.anchor == kNoAnchor) return Csv(r.Fail(kAnchor, "unknown anchor '" + std::string(r.Field(kAnchor)) + "'"));
    double rx = 0, fp = 0;
    bool has_rx = false, has_fp = false;
    if (!r.GetOptionalDouble(kRx, &rx, &has_rx) || !r.GetOptionalDouble(kFp, &fp, &has_fp)) return Csv(r.error());
    row.rx_minus_fp_db =
        has_rx && has_fp && !drop_diagnostics ? rx - fp : std::numeric_limits<double>::quiet_NaN();
    std::vector<RangeRow>& rows = log.tags[std::string(r.Field(kTag))];
    if (!rows.empty() && row.t_ns < rows.back().t_ns) return Csv(r.Fail(kT, "time goes backwards for this tag"));
    rows.push_back(row);
    ++log.rows;
  }
  if (r.has_error()) return Csv(r.error());
  return log;
}

const char* EstimatorName(Estimator e) {
  switch (e) {
    case Estimator::kEkf: return "ekf";
    case Estimator::kLegacy: return "legacy";
    case Estimator::kLeastSquares: return "ls";
    case Estimator::kWindow: return "window";
  }
  return "?";
}

bool EstimatorAvailable(Estimator e) { return e != Estimator::kWindow || kWindowEstimatorAvailable; }

EstimatorRun RunEstimator(Estimator e, const RangeLog& log, const EstimatorSettings& settings) {
  switch (e) {
    case Estimator::kEkf:
      return RunTracker<TagTracker, RangeObservation, MeasurementStatus, MeasurementResult>(log, settings);
    case Estimator::kLegacy:
      return RunTracker<legacy::TagTracker, legacy::RangeObservation, legacy::MeasurementStatus,
                        legacy::MeasurementResult>(log, settings);
    case Estimator::kLeastSquares: return RunLeastSquares(log, settings);
    case Estimator::kWindow: return RunWindow(log, settings);
  }
  return {};
}

}  // namespace uwb::bench
