// The accuracy report of `uwbctl accuracy --report DIR` (and bench/accuracy_bench --keep):
//   DIR/index.html     one self-contained page (inline CSS and SVG, no script, nothing fetched):
//                      summary table, 2-D error over time per tag, CDF of the 2-D error, the
//                      trajectory against truth on the site plan with 3-sigma ellipses, and for
//                      static points (static_points.h) the seed paper's per-point table
//   DIR/accuracy.json  the same numbers (docs/formats.md "accuracy.json"); also what
//                      `uwbctl accuracy --json` prints
// Every text taken from the inputs (tag and anchor ids, file names) is escaped.
// Host-only. Thread-safety: plain functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "sdk/uwbctl/replay/accuracy.h"
#include "sdk/uwbctl/replay/static_points.h"

namespace uwb {

struct ReportAnchor {
  std::string id;
  double x = 0, y = 0, z = 0;
};

struct AccuracyReportData {
  std::string title = "Accuracy report";
  std::string positions_path, truth_path, anchors_path;  // shown as given; anchors_path may be empty
  double skip_s = 0;
  DwellOptions dwell;
  // Draw the ellipse of every N-th scored fix of each tag; 0 = about 40 per tag.
  size_t ellipse_every = 0;

  AccuracyReport accuracy;
  Tracks truth;
  std::vector<ReportAnchor> anchors;  // optional: drawn on the site plan
  std::vector<PointAccuracy> points;  // static points (empty: no per-point table)
};

// Reads positions, truth and (when anchors_path is set) ANCHORS.csv, scores them and finds static
// points. kInvalidArgument with "file:line: reason" on bad input.
Result<AccuracyReportData> LoadAccuracyReportData(const AccuracyOptions& options, const std::string& anchors_path,
                                                  const DwellOptions& dwell);

std::string RenderAccuracyHtml(const AccuracyReportData& data);
// Pretty-printed JSON (2-space indent), ending in a newline.
std::string RenderAccuracyJson(const AccuracyReportData& data);
// Creates `dir` (and parents) if needed and writes index.html and accuracy.json there.
// kInvalidArgument naming the path when it cannot be created or written.
Status WriteAccuracyReport(const std::string& dir, const AccuracyReportData& data);

}  // namespace uwb
