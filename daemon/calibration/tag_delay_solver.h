// Tag antenna-delay calibration at a surveyed point (issue 13, part 2: "a tag placed at a surveyed
// point for 10 s gives its delay"; docs/calibration.md, "Tag calibration").
//
// MODEL: the anchor solver's (antenna_delay_solver.h), not a second one. The tag is one more board,
// at the surveyed point P, with its combined delay error d_t free; every anchor is a board at its
// surveyed position with its delay error held at 0 (its register is the calibrated value the survey
// holds). A tag-anchor range then measures
//   r_ta = |P - p_a| + d_t / 2 * kMetresPerDeviceTick + b(rx_dbm) + e
// b is the power-dependent bias (core/ranging/range_bias.h), subtracted per sample by PoolPairs; the
// ranges are pooled per anchor and d_t is the robust (Huber, then Tukey) weighted least-squares
// estimate over all anchors (SolveAntennaDelays with the anchors' delays known). Proposed register:
// current + round(d_t / 2) (TX and RX both get the value).
//
// CONSISTENCY: with d_t solved, each anchor's residual should be noise of its pair sigma. The
// chi-square of all anchors' residuals (rejected ones included) against their sigmas is compared to
// the 1 - consistency_p quantile of chi-square with (anchors - 1) degrees of freedom; above it, or
// when the anchor solver's moved-board test flags the tag (kFlagSuspectPosition), or when the robust
// loss rejected an anchor, the result is flagged `inconsistent` ("tag moved or wrong point", naming
// the anchors beyond outlier_z sigmas): the delay is still reported, never silently trusted.
//
// REFUSALS (kFailedPrecondition, naming what is missing): fewer than min_anchors anchors with
// accepted ranges (3: one anchor gives a delay but no check), fewer than min_ranges accepted ranges
// in all, a range to an anchor the list does not know (skipped and counted, not fatal).
//
// Units: metres, dBm, ticks. Thread-safety: pure function.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/antenna_delay_solver.h"
#include "daemon/calibration/calibration_types.h"

namespace uwb::calibration {

// One range of the tag to an anchor as measured: raw (no power-bias correction; the solver applies
// it), metres, with the received level of the frame it was timestamped on (NaN: unknown).
struct TagRange {
  BoardId anchor = 0;
  double range_m = 0;
  double rx_dbm = 0;
};

struct TagAnchor {
  BoardId id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // surveyed, site frame
};

// The anchor solver's options for a tag: its plausibility rule (a delay far from the boards'
// median) is off, since the median here is the anchors' known 0 and a tag's own spread is what is
// measured; the chi-square test below takes its place.
inline DelayOptions TagSolverDelayOptions() {
  DelayOptions o;
  o.max_delay_deviation_ticks = 1e9;
  return o;
}

struct TagDelayOptions {
  DelayOptions delay = TagSolverDelayOptions();  // pooling, robust loss, survey sigma
  int min_anchors = 3;
  int min_ranges = 20;
  double consistency_p = 1e-3;  // false-alarm probability of the chi-square test
  double outlier_z = 3.0;       // anchors named in the inconsistency note
};

struct TagAnchorResidual {
  BoardId anchor = 0;
  int samples = 0;           // accepted ranges pooled
  double distance_m = 0;     // |P - p_a|
  double measured_m = 0;     // pooled, power-corrected
  double residual_m = 0;     // measured - (distance + d_t / 2 * kMetresPerDeviceTick)
  double sigma_m = 0;
  double weight = 1;         // robust weight; 0 = rejected
};

struct TagDelayResult {
  BoardId tag = 0;
  double delay_error_ticks = 0;    // d_t (true minus configured, TX + RX)
  double sigma_ticks = 0;          // its standard error
  uint16_t current_register_ticks = 16385;
  uint16_t proposed_register_ticks = 16385;
  int ranges = 0;                  // accepted ranges used
  int skipped_ranges = 0;          // to an anchor not in the list, or rejected by PoolPairs
  std::vector<TagAnchorResidual> anchors;  // one per anchor heard, in the anchor list's order
  double chi2 = 0;
  int dof = 0;
  double chi2_limit = 0;           // the test's threshold
  bool inconsistent = false;       // tag moved or wrong point (see the top of this file)
  std::string note;                // why inconsistent; "" otherwise
  std::vector<std::string> problems;  // the anchor solver's, and every skipped range in words
};

Result<TagDelayResult> SolveTagDelay(BoardId tag, const Eigen::Vector3d& point_m, uint16_t current_register_ticks,
                                     const std::vector<TagRange>& ranges, const std::vector<TagAnchor>& anchors,
                                     const TagDelayOptions& options = {});

// The 1 - p quantile of chi-square with `dof` degrees of freedom (Wilson-Hilferty; dof >= 1).
double ChiSquareQuantile(int dof, double p);

}  // namespace uwb::calibration
