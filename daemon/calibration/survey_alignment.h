// Survey alignment (issue 13): moves a self-survey solution rigidly onto today's survey, so that its
// positions, and each anchor's displacement, are in the site's frame rather than in the frame the
// run's constraints (origin, +x, +y) defined. Without it, accepting a self-survey (or part of one)
// would move the site's frame with it.
//
// Model: surveyed = R * solved + t, R a proper rotation (no mirror, no scale: the solver's frame
// constraints fix the mirror, the ranges fix the scale). kYawOnly (heights known, as the
// self-survey's heights-known mode fixes them): R about z only, t in x, y. kFull (heights solved):
// R in 3-D (Kabsch with det = +1), t in 3-D.
// Robust (leave-one-out): while more than the minimum remain (3, or 2 for kYawOnly), the anchor that
// stands out most against a fit of the others is dropped if it lies further than max(outlier_m,
// 3 x their rms) from where that fit puts it; the dropped ones moved or were surveyed wrong.
// Thread-safety: pure functions.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "core/common/status.h"
#include "daemon/calibration/calibration_types.h"

namespace uwb::calibration {

enum class AlignmentMode { kYawOnly, kFull };

struct SurveyAlignment {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  std::vector<BoardId> used;      // anchors the final fit used
  std::vector<BoardId> outliers;  // anchors left out (moved, or a wrong survey)
  double rms_m = 0;               // residual rms over `used`

  Eigen::Vector3d Apply(const Eigen::Vector3d& solved_m) const { return rotation * solved_m + translation_m; }
  Eigen::Matrix3d ApplyCovariance(const Eigen::Matrix3d& c) const { return rotation * c * rotation.transpose(); }
};

// `pairs`: (board, solved position, surveyed position). kDegenerate when fewer than 2 (kYawOnly) or
// 3 (kFull) boards are given or their surveyed positions do not fix the rotation (coincident in xy;
// collinear for kFull).
Result<SurveyAlignment> AlignToSurvey(
    const std::vector<std::pair<BoardId, std::pair<Eigen::Vector3d, Eigen::Vector3d>>>& pairs, AlignmentMode mode,
    double outlier_m = 0.10);

}  // namespace uwb::calibration
