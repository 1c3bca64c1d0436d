#include "core/geometry/information.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

namespace uwb {
namespace {

template <int D>
Result<Eigen::Matrix<Scalar, D, D>> Invert(const Eigen::Matrix<Scalar, D, D>& info, Scalar max_condition) {
  using Mat = Eigen::Matrix<Scalar, D, D>;
  using Vec = Eigen::Matrix<Scalar, D, 1>;
  if (!info.allFinite()) {
    return Status(StatusCode::kDegenerate, "multilateration: non-finite information matrix");
  }
  const Eigen::SelfAdjointEigenSolver<Mat> es(info);
  const Vec ev = es.eigenvalues();  // ascending
  if (!(ev(0) > 0) || !(ev(D - 1) <= ev(0) * EffectiveConditionLimit(max_condition))) {
    return Status(StatusCode::kDegenerate,
                  "multilateration: ill-conditioned geometry (position not observable)");
  }
  const Vec inv = ev.cwiseInverse();
  const Mat v = es.eigenvectors();
  Mat cov = v * inv.asDiagonal() * v.transpose();
  return Mat((cov + cov.transpose()) / Scalar(2));
}

}  // namespace

Scalar EffectiveConditionLimit(Scalar requested) {
  const Scalar cap = Scalar(0.01) / std::numeric_limits<Scalar>::epsilon();
  return requested < cap ? requested : cap;
}

Result<Matrix2> InvertInformation(const Matrix2& info, Scalar max_condition) {
  return Invert<2>(info, max_condition);
}

Result<Matrix3> InvertInformation(const Matrix3& info, Scalar max_condition) {
  return Invert<3>(info, max_condition);
}

DilutionOfPrecision DopFromCovariance(const Matrix2& unit_cov) {
  DilutionOfPrecision dop;
  dop.hdop = std::sqrt(unit_cov(0, 0) + unit_cov(1, 1));
  dop.pdop = dop.hdop;
  dop.gdop = dop.hdop;
  dop.vdop = 0;
  return dop;
}

DilutionOfPrecision DopFromCovariance(const Matrix3& unit_cov) {
  DilutionOfPrecision dop;
  dop.hdop = std::sqrt(unit_cov(0, 0) + unit_cov(1, 1));
  dop.vdop = std::sqrt(unit_cov(2, 2));
  dop.pdop = std::sqrt(unit_cov.trace());
  dop.gdop = dop.pdop;
  return dop;
}

}  // namespace uwb
