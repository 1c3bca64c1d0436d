// Antenna-delay calibration from inter-anchor ranges and the surveyed positions (issue 13, part 2).
//
// MODEL. Board i's radio has true TX and RX antenna delays T_i, R_i (ticks) and is configured with
// TX_ANTD = t_i and RX delay = r_i. Its combined delay error is
//   d_i = (T_i - t_i) + (R_i - r_i)                                    [ticks]
// A DS-TWR (or SS-TWR) exchange between i and j then measures
//   r_ij = |p_i - p_j| + (d_i + d_j) / 2 * kMetresPerDeviceTick + b(P_ij) + e_ij
// where kMetresPerDeviceTick = c / (128 x 499.2 MHz) ~= 4.69 mm, b(P) is the power-dependent range
// bias at received level P (core/ranging/range_bias.h, subtracted per sample by PoolPairs) and e_ij
// noise. Only the SUM T + R of a board is observable from ranges; the solver estimates d_i per board.
//
// REGISTERS. The firmware sets TX_ANTD and the RX delay of an anchor both to the survey's one
// antenna_delay_ticks value D_i (firmware/app/board.cpp). Zeroing d_i means adding d_i / 2 to each:
//   proposed D_i = current D_i + d_i / 2   (rounded to a whole tick; the split is equal by
// convention, the TX/RX split is not observable). Rounding leaves at most 1 tick of combined error.
//
// SOLVE. Positions are held at the survey (it is the reference); d is found by robust weighted least
// squares (range_network.h: Huber, then Tukey) over every pair that heard each other. Per board:
// d_i, its sigma, residual RMS, flags. Observability, per connected component of the pair graph: d
// is determined when the component holds a board of known delay, or has at least 3 boards and an odd
// cycle (any triangle); a component with fewer than 3 boards or a bipartite one is reported
// (kDegenerate), naming its boards. Unconnected but observable groups are solved each on its own, and
// the split is listed in `problems`.
//
// MOVED ANCHOR. A delay error shifts all of a board's pair residuals by the same amount; a position
// error p_true - p_survey = delta shifts the pair with j by u_ij . delta (u_ij the unit vector from j to
// i): residuals that vary with direction, which no set of delays absorbs. After a Huber solve, every
// board with at least min_outlier_pairs pairs beyond outlier_z sigmas is a candidate; for each, the
// solve is repeated with its position free (x, y, and z when its pairs have a vertical component). The
// candidate whose release lowers the chi-square most, by at least suspect_fraction of the excess over
// the dof and with a displacement of at least min_displacement_m, is flagged kFlagSuspectPosition;
// its position stays free (re-estimated with its delay; reported as suspected_displacement_m) so it
// does not bias the others, and the search repeats (at most max_suspects boards). A single bad pair
// (NLOS) makes one outlier per board: it is left to the robust loss, which rejects it and names it
// (kFlagRejectedPairs on both boards). With few boards (5: 4 pairs each) a board's delay and
// displacement share its few pairs, and a displacement towards or away from all of them looks like a
// delay: such a board is caught by plausibility instead: an estimated d_i further than
// max_delay_deviation_ticks from the median of all boards' d is flagged kFlagSuspectPosition too
// (no displacement estimate). Default 150 ticks: one board alone biasing its pairs by 35 cm, beyond
// the unit-to-unit spread seen on DW1000/DW3000 boards (about 15 cm, over 30 cm not unusual). And a
// board holding at least suspect_rejected_pairs of the pairs the robust loss rejected, strictly more
// than any other board, is flagged too (its pairs, not one link, disagree with the survey). The
// boards flagged by these two rules are then left out: the other boards' delays are solved again
// without their pairs (when the rest stays observable), and the flagged boards keep the values of the
// first solve.
//
// Thread-safety: pure function.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/calibration_types.h"
#include "daemon/calibration/range_network.h"
#include "daemon/calibration/range_pairs.h"

namespace uwb::calibration {

// A board of the survey: its surveyed antenna position (absent: unknown) and its current delay setting.
struct SurveyBoard {
  BoardId id = 0;
  std::optional<Eigen::Vector3d> position_m;
  uint16_t antenna_delay_ticks = 16385;  // the one value written to TX_ANTD and the RX delay
  // Set: this board's combined delay error is known (e.g. 0 for anchors calibrated already) and held,
  // not solved (reported with kFlagFixed, estimated = false). Tag calibration: the anchors known, the
  // tag at a surveyed point P as a board with position P; one range to a known board determines it.
  std::optional<double> known_delay_error_ticks;
};

struct DelayOptions {
  PairOptions pairs;
  NetworkOptions network;
  // Standard deviation of a surveyed coordinate, m: adds 2 * survey_sigma_m^2 to every pair's variance.
  double survey_sigma_m = 0.01;
  // Moved-anchor test (see the top of this file).
  double outlier_z = 3.0;
  int min_outlier_pairs = 3;
  double suspect_fraction = 0.6;  // of the chi-square excess a release must explain
  double min_displacement_m = 0.05;
  int max_suspects = 3;
  double max_delay_deviation_ticks = 150.0;
  int suspect_rejected_pairs = 2;
  bool displacement_horizontal_only = false;  // fit delta in x, y only (heights trusted)
  double low_confidence_sigma_ticks = 3.0;    // kFlagLowConfidence above this
};

struct PairResidual {
  BoardId a = 0;
  BoardId b = 0;
  double measured_m = 0;   // pooled, power-corrected
  double expected_m = 0;   // survey distance + (d_a + d_b) / 2 * kMetresPerDeviceTick
  double residual_m = 0;   // measured - expected
  double sigma_m = 0;
  double weight = 1;       // robust weight; 0 = rejected
  int samples = 0;
};

struct BoardDelay {
  BoardId id = 0;
  bool estimated = false;
  double delay_error_ticks = 0;  // d_i (true minus configured, TX + RX)
  double sigma_ticks = 0;
  uint16_t current_register_ticks = 0;
  uint16_t proposed_register_ticks = 0;  // current + round(d_i / 2), clamped to 0..65535
  int pairs = 0;
  int rejected_pairs = 0;
  double residual_rms_m = 0;      // over its accepted pairs
  double max_abs_residual_m = 0;  // over all its pairs
  std::optional<Eigen::Vector3d> suspected_displacement_m;  // estimated true minus surveyed position
  uint32_t flags = 0;
  std::string note;  // why it is flagged or not estimated; "" when all is well
};

struct DelayCalibration {
  std::vector<BoardDelay> boards;  // one per board of the survey or the ranges, in survey order first
  std::vector<PairResidual> pairs;
  std::vector<RejectedSample> rejected_samples;
  std::vector<std::string> problems;  // every exclusion, rejection and flag in words
  bool complete = false;  // every board estimated (or known) and nothing rejected or flagged suspect
  double reduced_chi2 = 0;
  int iterations = 0;
};

Result<DelayCalibration> SolveAntennaDelays(const std::vector<RangeSample>& ranges,
                                            const std::vector<SurveyBoard>& survey,
                                            const DelayOptions& options = {});

}  // namespace uwb::calibration
