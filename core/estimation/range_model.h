// Range measurement model: predicted range from tag to anchor and its gradient.
//
// h(p) = |p - a| (metres, site frame). The gradient (p - a)/|p - a| is a unit vector; it is undefined
// where the tag estimate sits on the anchor, so below kMinJacobianRange_m the prediction reports
// `jacobian_valid = false` and a zero gradient instead of dividing by ~0. The range is 1-Lipschitz
// in the position, so a caller may then bound the predicted-range variance by trace(P_pos).
// Pure function; thread-safe; no heap.
#pragma once

#include "core/common/scalar.h"

namespace uwb {

// Below this predicted range (metres) the gradient is not trusted.
inline constexpr Scalar kMinJacobianRange_m = Scalar(1e-3);

struct RangePrediction {
  Scalar range_m = 0;
  Vector3 gradient = Vector3::Zero();  // d range / d tag position; zero when !jacobian_valid
  bool jacobian_valid = false;
};

RangePrediction PredictRange(const Vector3& tag_position, const Vector3& anchor_position);

}  // namespace uwb
