// Accuracy of an estimated track against ground truth: the numbers a user quotes for a replay or a
// simulated run (`uwbctl accuracy`, README quick start).
//
// Truth rows (t_ns,tag,x,y,z) are linearly interpolated to each estimate's timestamp; an estimate
// outside the truth's time span of its tag is not scored (counted as `unscored`). Host-only.
// Thread-safety: none.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace uwb {

struct ErrorStats {
  uint64_t count = 0;
  double mean_m = 0;
  double rms_m = 0;
  double median_m = 0;
  double p95_m = 0;
  double max_m = 0;
};

struct TagAccuracy {
  ErrorStats horizontal;  // error in x,y
  ErrorStats spatial;     // error in x,y,z
  uint64_t unscored = 0;
};

struct AccuracyReport {
  std::map<std::string, TagAccuracy> tags;
  TagAccuracy all;
};

struct AccuracyOptions {
  std::string positions_path;  // POSITIONS.csv (docs/formats.md); columns after t_ns,tag,x,y,z ignored
  std::string truth_path;      // TRUTH.csv: t_ns,tag,x,y,z
  // Estimates before (first estimate of the tag + skip_s) are not scored (filter convergence).
  double skip_s = 0;
};

// Returns false with `*error` set ("file:line: reason") on unreadable or malformed input.
bool ComputeAccuracy(const AccuracyOptions& options, AccuracyReport* report, std::string* error);

// Summary statistics of a list of errors (sorted in place).
ErrorStats SummariseErrors(std::vector<double>* errors);

}  // namespace uwb
