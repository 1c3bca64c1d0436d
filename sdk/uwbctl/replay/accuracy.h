// Accuracy of an estimated track against ground truth: the numbers a user quotes for a replay or a
// simulated run (`uwbctl accuracy`, README quick start, bench/accuracy_bench).
//
// Truth rows (t_ns,tag,x,y,z) are linearly interpolated to each estimate's timestamp; an estimate
// outside the truth's time span of its tag is not scored (counted as `unscored`). Errors are in
// metres: "horizontal" is the 2-D error in x,y, "spatial" the 3-D error.
// Host-only. Thread-safety: plain functions and values; no shared state.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace uwb {

// One row of a track: an estimate (POSITIONS.csv) or a truth sample (truth.csv). Site frame, metres.
struct TrackPoint {
  int64_t t_ns = 0;
  double x = 0, y = 0, z = 0;
  // Horizontal position covariance, m^2 (POSITIONS.csv cov_xx, cov_xy, cov_yy); has_cov false when
  // the file has no such columns (truth, or a track without covariance).
  bool has_cov = false;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;
};

// Rows grouped by tag id, each tag's rows in time order (as in the file).
using Tracks = std::map<std::string, std::vector<TrackPoint>>;

// Reads t_ns,tag,x,y,z (required) and cov_xx,cov_xy,cov_yy (used when all three are in the header) of
// every row; other columns are ignored. kInvalidArgument with "file:line: reason" on an unreadable file,
// a bad value, or time going backwards within a tag.
Result<Tracks> ReadTrackCsv(const std::string& path);

// Truth of one tag at `t_ns` by linear interpolation; nullopt outside the truth's time span.
std::optional<TrackPoint> TruthAt(const std::vector<TrackPoint>& truth, int64_t t_ns);

struct ErrorStats {
  uint64_t count = 0;
  double mean_m = 0;
  double rms_m = 0;
  double median_m = 0;
  double p95_m = 0;
  double max_m = 0;
};

// One scored estimate: its errors and the truth it was compared with.
struct ScoredFix {
  TrackPoint estimate;
  TrackPoint truth;     // interpolated to estimate.t_ns
  double error_2d_m = 0;
  double error_3d_m = 0;
};

struct TagAccuracy {
  ErrorStats horizontal;  // error in x,y
  ErrorStats spatial;     // error in x,y,z
  uint64_t unscored = 0;
  std::vector<ScoredFix> fixes;  // every scored estimate in time order (empty for the "all" entry)
};

struct AccuracyReport {
  std::map<std::string, TagAccuracy> tags;
  TagAccuracy all;  // every tag's scored estimates pooled (fixes left empty)
};

struct AccuracyOptions {
  std::string positions_path;  // POSITIONS.csv (docs/formats.md); columns after t_ns,tag,x,y,z ignored
  std::string truth_path;      // TRUTH.csv: t_ns,tag,x,y,z
  // Estimates before (first estimate of the tag + skip_s) are not scored (filter convergence).
  double skip_s = 0;
};

// Scores in-memory tracks (see AccuracyOptions::skip_s). A tag without truth is wholly unscored.
AccuracyReport ScoreTracks(const Tracks& estimates, const Tracks& truth, double skip_s);

// Reads both files and scores them. kInvalidArgument ("file:line: reason") on bad input.
Result<AccuracyReport> ComputeAccuracy(const AccuracyOptions& options);

// Summary statistics of a list of errors (sorted in place). Percentiles are nearest-rank.
ErrorStats SummariseErrors(std::vector<double>* errors);

}  // namespace uwb
