// Where an estimator's error comes from: its scored fixes split by how many distinct anchors the
// tag was heard from in the second before the fix (0, 1, 2, 3+) and by whether the truth stood still
// (speed below a threshold over the fix's surrounding second) or moved. accuracy_bench --breakdown
// prints it per scenario and estimator, pooled over the seeds (bench/README.md).
// Host-only (bench). Plain values and functions; no shared state.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "bench/accuracy_estimators.h"
#include "sdk/uwbctl/replay/accuracy.h"

namespace uwb::bench {

struct ErrorBreakdown {
  static constexpr int kHeardClasses = 4;  // 0, 1, 2, 3 or more anchors heard in the last second
  struct Cell {
    uint64_t fixes = 0;
    double sum_sq_m2 = 0;  // sum of squared 2-D errors
  };
  // cells[heard class][0 = still, 1 = moving]
  std::array<std::array<Cell, 2>, kHeardClasses> cells{};

  void Merge(const ErrorBreakdown& other);
  uint64_t fixes() const;
  double sum_sq_m2() const;
};

// Splits the fixes of `report` (ScoreTracks with its per-fix data kept) by the ranges of `log` and the
// motion of each fix's interpolated truth; a truth speed below `still_speed_mps` (over the second
// around the fix, from `truth`) counts as still. Fixes of tags absent from the log count as 0 heard.
ErrorBreakdown BreakDownErrors(const AccuracyReport& report, const RangeLog& log, const Tracks& truth,
                               double still_speed_mps = 0.05);

// One line per non-empty cell: "<indent>heard 2 still: 590 fixes, rmse 1.154 m, 66 % of the squared error".
std::string FormatBreakdown(const ErrorBreakdown& b, const std::string& indent);

}  // namespace uwb::bench
