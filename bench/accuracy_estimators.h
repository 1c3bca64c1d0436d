// The estimators bench/accuracy_bench compares, run in-process, causally and UWB-only over a recorded
// range log: each estimate uses only the ranges up to its epoch (the rows of a tag sharing t_ns),
// and nothing but ranges (and, where the log has them and the run keeps them, rx/fp powers).
//
//   ekf     the current core TagTracker (core/estimation/tag_tracker.h), as `uwbctl replay` runs it
//   legacy  the frozen pre-issue-11 tracker (bench/legacy/tag_tracker.h)
//   ls      per-epoch least squares: core Multilaterate over that epoch's ranges, no memory
//   window  the gateway's sliding-window estimator (issue 11 item 5): see RunWindow below
//
// Host-only (bench). Thread-safety: plain functions.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/estimation/filter_settings.h"
#include "core/geometry/site_bounds.h"
#include "sdk/uwbctl/replay/accuracy.h"
#include "sdk/uwbctl/replay/anchors_csv.h"

namespace uwb::bench {

struct RangeRow {
  int64_t t_ns = 0;
  uint16_t anchor = 0;       // index into RangeLog::anchors.table
  double range_m = 0;
  double rx_minus_fp_db = 0;  // NaN: no diagnostics
};

struct RangeLog {
  AnchorSet anchors;
  std::map<std::string, std::vector<RangeRow>> tags;  // rows of each tag in file order
  uint64_t rows = 0;
};

// Reads ANCHORS.csv and RANGES.csv (docs/formats.md) with the replay's readers. `drop_diagnostics`
// ignores rx_dbm/fp_dbm (a ranges-only log). Any bad row is an error ("file:line: reason").
Result<RangeLog> LoadRangeLog(const std::string& anchors_path, const std::string& ranges_path,
                              bool drop_diagnostics);

enum class Estimator { kEkf, kLegacy, kLeastSquares, kWindow };
const char* EstimatorName(Estimator e);
// Whether the estimator is built in (the window estimator is not yet: RunWindow).
bool EstimatorAvailable(Estimator e);

struct EstimatorSettings {
  FilterSettings filter;  // defaults, as `uwbctl replay` without --filter
  // Fixed-height mode per tag (2-D at that height, metres); a tag not listed runs in filter.mode.
  std::map<std::string, double> fixed_height_m;
  // Site bounds given to the trackers that take them (TagTracker::SetBounds); none by default.
  SiteBounds bounds;
};

struct EstimatorRun {
  Tracks tracks;            // one estimate per epoch with a fix (TrackPoint with horizontal covariance)
  uint64_t ranges = 0;      // ranges given to the estimator
  uint64_t gate_rejected = 0;  // of those, rejected by the innovation gate (trackers only)
  uint64_t epochs = 0;
};

EstimatorRun RunEstimator(Estimator e, const RangeLog& log, const EstimatorSettings& settings);

}  // namespace uwb::bench
