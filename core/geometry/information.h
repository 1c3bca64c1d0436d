// Inverting a position information matrix (sum of u u^T / sigma^2 over the anchors' unit
// line-of-sight vectors u) into a covariance, and DOP from a unit-sigma covariance.
// Fixed-size, no heap, thread-safe.
#pragma once

#include "core/common/scalar.h"
#include "core/common/status.h"
#include "core/geometry/multilateration.h"

namespace uwb {

// The largest condition number a Scalar solution can honour: min(requested, 0.01 / epsilon).
Scalar EffectiveConditionLimit(Scalar requested);

// Inverse of a symmetric positive-definite information matrix through its eigen-decomposition.
// kDegenerate when it is not positive definite or its condition number exceeds `max_condition`.
Result<Matrix2> InvertInformation(const Matrix2& info, Scalar max_condition);
Result<Matrix3> InvertInformation(const Matrix3& info, Scalar max_condition);

// DOP from the unit-sigma covariance. 2D: hdop = pdop = gdop, vdop = 0.
DilutionOfPrecision DopFromCovariance(const Matrix2& unit_cov);
DilutionOfPrecision DopFromCovariance(const Matrix3& unit_cov);

}  // namespace uwb
