// Static-point accuracy (the seed paper's table): for a truth that rests at points in turn (a static
// grid such as firmware/sim/scenarios/paper-grid.toml, or the stops of a stop-and-go walk), the mean
// and standard deviation of the 2-D error per point.
//
// Dwell: a maximal run of consecutive truth rows of one tag that stay within `tolerance_m` (3-D) of
// the run's first row and span at least `min_dwell_s` (first to last row). The tag arrives at the
// first row. Only estimates in [arrival + settle_s, last row] are scored, so the jump or walk between
// points and the filter's settling after it are not. Dwells of one tag at the same point (within
// tolerance_m) are one point (a second pass over a grid adds to it). Units: metres, seconds.
// Host-only. Thread-safety: plain functions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sdk/uwbctl/replay/accuracy.h"

namespace uwb {

struct DwellOptions {
  double min_dwell_s = 5.0;   // shortest rest that counts as a point
  double tolerance_m = 0.01;  // truth movement still counted as resting
  double settle_s = 2.0;      // not scored after each arrival
};

struct Dwell {
  int64_t start_ns = 0;  // arrival: first truth row at the point
  int64_t end_ns = 0;    // last truth row at the point
  double x = 0, y = 0, z = 0;
};

// Dwells of one tag's truth rows (in time order), in time order.
std::vector<Dwell> DetectDwells(const std::vector<TrackPoint>& truth, const DwellOptions& options);

struct PointAccuracy {
  std::string tag;
  double x = 0, y = 0, z = 0;  // the resting position (truth)
  size_t dwells = 0;           // visits
  uint64_t settling = 0;       // estimates inside a dwell but within settle_s of its arrival
  ErrorStats horizontal;       // of the scored estimates
  double sigma_2d_m = 0;       // sample standard deviation of their 2-D errors (0 below 2 samples)
};

struct StaticPointsSummary {
  size_t points = 0;
  double mean_of_means_m = 0;
  double max_mean_m = 0;
  double max_sigma_m = 0;
};

// Per point of every tag in `report` (scored fixes) whose truth has dwells; ordered by tag, then by
// first arrival.
std::vector<PointAccuracy> ScoreStaticPoints(const AccuracyReport& report, const Tracks& truth,
                                             const DwellOptions& options);
// Points with no scored estimate do not count.
StaticPointsSummary SummarisePoints(const std::vector<PointAccuracy>& points);

}  // namespace uwb
