// ComputeDop (declared in multilateration.h).
#include <cmath>

#include "core/geometry/anchor_geometry.h"
#include "core/geometry/information.h"
#include "core/geometry/multilateration.h"

namespace uwb {
namespace {

template <int D>
Result<DilutionOfPrecision> Dop(const Vector3* anchors, size_t count, const Vector3& position) {
  const MultilaterationOptions defaults;
  Eigen::Matrix<Scalar, D, D> info = Eigen::Matrix<Scalar, D, D>::Zero();
  for (size_t i = 0; i < count; ++i) {
    const Vector3 diff = position - anchors[i];
    const Scalar d = diff.norm();
    if (d < Scalar(1e-3)) continue;
    const Eigen::Matrix<Scalar, D, 1> u = diff.template head<D>() / d;
    info += u * u.transpose();
  }
  const Result<Eigen::Matrix<Scalar, D, D>> cov = InvertInformation(info, defaults.max_condition_number);
  if (!cov.ok()) return cov.status();
  return DopFromCovariance(*cov);
}

}  // namespace

Result<DilutionOfPrecision> ComputeDop(const Vector3* anchor_positions, size_t count,
                                       const Vector3& position, bool fixed_height_mode) {
  if (!position.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "dop: position not finite");
  }
  const MultilaterationOptions defaults;
  const Result<AnchorFrame> frame =
      AnalyzeAnchorGeometry(anchor_positions, count, fixed_height_mode, defaults.min_anchor_spread_ratio);
  if (!frame.ok()) return frame.status();
  if (fixed_height_mode) return Dop<2>(anchor_positions, count, position);
  return Dop<3>(anchor_positions, count, position);
}

}  // namespace uwb
