// Anchor self-survey from inter-anchor ranges (issue 13, part 3).
//
// ASSUMPTION: the antenna delays are known. Ranges carry (d_i + d_j)/2 of delay error (see
// antenna_delay_solver.h) and a common delay offset is indistinguishable from a scale of the network
// (and per-board delays from per-board radial shifts), so delays and positions are not jointly
// observable from inter-anchor ranges alone. The solver takes each board's remaining combined delay
// error d_i (0 when the boards are calibrated, the usual case: calibrate delays first, on a surveyed
// reference or with the three-device method) and holds it fixed. The power-dependent range bias is
// corrected per sample (range_pairs.h).
//
// FRAME (the gauge): ranges fix the shape, never the placement. The user fixes it with constraints:
//   origin   x = y = 0;
//   plus_x   y = 0, x > 0;
//   plus_y   y > 0 (fixes the mirror; optional when known positions fix it);
//   heights  z of a board fixed (kHeightsKnown: every board's height is required and fixed, the
//            problem is 2-D in x, y with 3-D ranges);
//   known    positions fixed in x, y, z.
// k3D (heights solved): the frame anchors' z (origin, plus_x, plus_y) are fixed to their known heights,
// or to the origin's height (0 when not given) when not given: the plane they span is the frame's
// horizontal. The mirror through that plane is resolved by any other known heights, else by
// others_below_frame_plane (anchors mounted lower than the frame anchors); it is reported.
//
// METHOD: distances corrected for delays (missing pairs completed by shortest paths through the
// graph), classical MDS (2-D on horizontal distances when heights are known, else 3-D), a rigid fit
// (rotation, mirror chosen) of the MDS shape onto the constraint points, the constrained coordinates
// set exactly, then robust Gauss-Newton (range_network.h: Huber then Tukey). Covariance per board: the
// 3x3 block of (J^T W J)^-1 with the gauge fixed by the constraints (fixed coordinates have zero
// variance).
//
// DEGENERATE (kDegenerate, named): fewer than 3 boards (4 in 3-D), a disconnected pair graph, the
// constraints' boards missing or unheard, anchors collinear in xy, coplanar when 3-D is asked, the
// mirror not fixed, or any direction the information matrix leaves free. Coplanar (3-D) is tested twice:
// on the MDS shape, and on the solution (a refit with the solved heights held on one plane must cost significantly more chi-square).
// BAD INPUT: rejected samples, unheard boards (kFlagNoData, not positioned) and pairs rejected by the
// robust loss are all listed in `problems`; a board with fewer pairs than needed for a unique
// position gets kFlagFewPairs.
//
// Thread-safety: pure function.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/calibration_types.h"
#include "daemon/calibration/range_network.h"
#include "daemon/calibration/range_pairs.h"

namespace uwb::calibration {

enum class SurveyMode { kHeightsKnown, k3D };

struct SurveyConstraints {
  SurveyMode mode = SurveyMode::kHeightsKnown;
  std::optional<BoardId> origin;
  std::optional<BoardId> plus_x;
  std::optional<BoardId> plus_y;
  std::vector<std::pair<BoardId, double>> heights_m;
  std::vector<std::pair<BoardId, Eigen::Vector3d>> known_positions_m;
  bool others_below_frame_plane = true;  // k3D mirror when no other height says
};

struct SurveyOptions {
  PairOptions pairs;
  NetworkOptions network;
  double min_spread_ratio = 0.02;       // AnalyzeAnchorGeometry's collinear / coplanar limit
  double low_confidence_sigma_m = 0.10; // kFlagLowConfidence when the largest axis sigma is above
  // k3D: kDegenerate (coplanar) when holding the solved heights on the solution's best plane raises the
  // chi-square by less than this upper quantile (in standard normal units; 3.09: 99.9 %) of
  // chi-square(number of solved heights).
  double coplanar_quantile_z = 3.09;
};

struct BoardPosition {
  BoardId id = 0;
  bool estimated = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  int pairs = 0;
  int rejected_pairs = 0;
  double residual_rms_m = 0;
  uint32_t flags = 0;
  std::string note;
};

struct SelfSurvey {
  std::vector<BoardPosition> boards;  // in the order of `boards` given, then boards only in the ranges
  std::vector<std::string> problems;
  std::vector<RejectedSample> rejected_samples;
  bool complete = false;
  bool mirror_from_hint = false;  // k3D: the z mirror was chosen by others_below_frame_plane
  double reduced_chi2 = 0;
  int iterations = 0;
};

// `boards`: the boards to position (may be empty: every board in the ranges). `delay_error_ticks`:
// the remaining combined delay error per board (absent: 0).
Result<SelfSurvey> SolveSelfSurvey(const std::vector<RangeSample>& ranges, const std::vector<BoardId>& boards,
                                   const SurveyConstraints& constraints,
                                   const std::vector<std::pair<BoardId, double>>& delay_error_ticks = {},
                                   const SurveyOptions& options = {});

}  // namespace uwb::calibration
