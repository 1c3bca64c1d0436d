#include "core/geometry/anchor_geometry.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace uwb {

Result<AnchorFrame> AnalyzeAnchorGeometry(const Vector3* anchors, size_t count, bool fixed_height_mode,
                                          Scalar min_spread_ratio, bool allow_coplanar) {
  if (anchors == nullptr) {
    return Status(StatusCode::kInvalidArgument, "multilateration: null anchor array");
  }
  const size_t needed = fixed_height_mode ? 3 : 4;
  if (count < needed) {
    return Status(StatusCode::kDegenerate,
                  fixed_height_mode ? "multilateration: 2D needs at least 3 anchors"
                                    : "multilateration: 3D needs at least 4 anchors");
  }
  AnchorFrame frame;
  Vector3 sum = Vector3::Zero();
  for (size_t i = 0; i < count; ++i) {
    if (!anchors[i].allFinite()) {
      return Status(StatusCode::kInvalidArgument, "multilateration: non-finite anchor position");
    }
    sum += anchors[i];
  }
  const Scalar n = static_cast<Scalar>(count);
  frame.centroid = sum / n;
  Matrix3 scatter = Matrix3::Zero();
  for (size_t i = 0; i < count; ++i) {
    const Vector3 d = anchors[i] - frame.centroid;
    scatter += d * d.transpose();
  }
  scatter /= n;
  const Scalar spread2 = scatter.trace();
  // Below 1 mm RMS there is no layout to speak of.
  if (!(spread2 > Scalar(1e-6))) {
    return Status(StatusCode::kDegenerate, "multilateration: anchors coincide");
  }
  frame.scale = std::sqrt(spread2);
  const Matrix3 normalised = scatter / spread2;

  if (fixed_height_mode) {
    const Matrix2 xy = normalised.topLeftCorner<2, 2>();
    const Eigen::SelfAdjointEigenSolver<Matrix2> es(xy);
    const Vector2 ev = es.eigenvalues();  // ascending
    if (!(ev(1) > Scalar(1e-6))) {
      return Status(StatusCode::kDegenerate,
                    "multilateration: anchors share one xy position (2D needs xy spread)");
    }
    frame.second_axis_ratio = std::sqrt(std::fmax(ev(0), Scalar(0)) / ev(1));
    frame.third_axis_ratio = 0;
    if (frame.second_axis_ratio < min_spread_ratio) {
      return Status(StatusCode::kDegenerate, "multilateration: anchors collinear in xy (2D)");
    }
    return frame;
  }

  const Eigen::SelfAdjointEigenSolver<Matrix3> es(normalised);
  const Vector3 ev = es.eigenvalues();  // ascending
  frame.second_axis_ratio = std::sqrt(std::fmax(ev(1), Scalar(0)) / ev(2));
  frame.third_axis_ratio = std::sqrt(std::fmax(ev(0), Scalar(0)) / ev(2));
  frame.plane_normal = es.eigenvectors().col(0).normalized();
  if (frame.second_axis_ratio < min_spread_ratio) {
    return Status(StatusCode::kDegenerate, "multilateration: anchors collinear");
  }
  if (frame.third_axis_ratio < min_spread_ratio) {
    if (allow_coplanar) {
      frame.coplanar = true;
      return frame;
    }
    return Status(StatusCode::kDegenerate,
                  "multilateration: anchors coplanar, z has a mirror ambiguity (use 2D fixed height)");
  }
  return frame;
}

}  // namespace uwb
