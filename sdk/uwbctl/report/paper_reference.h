// The seed paper's static test (shared reference paper-facts.md, table "Static test"): mean and
// standard deviation of the 2-D error at each of its 35 grid points, tag at z = 0, five anchors in a
// 10 m x 8 m room (firmware/sim/scenarios/paper-grid.toml reproduces the layout).
// Host-only. Thread-safety: immutable data.
#pragma once

#include <span>

namespace uwb {

struct PaperPoint {
  double x_m, y_m;
  double mean_m, sigma_m;  // the paper's mu and sigma, converted from cm
};

std::span<const PaperPoint> PaperGridPoints();
// The paper's point within `tolerance_m` of (x, y), or null.
const PaperPoint* FindPaperPoint(double x_m, double y_m, double tolerance_m = 0.05);
// Mean of the paper's 35 means (about 0.43 m).
double PaperMeanOfMeansM();

}  // namespace uwb
