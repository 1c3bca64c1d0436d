#include "core/estimation/range_model.h"

namespace uwb {

RangePrediction PredictRange(const Vector3& tag_position, const Vector3& anchor_position) {
  RangePrediction out;
  const Vector3 d = tag_position - anchor_position;
  out.range_m = d.norm();
  if (out.range_m >= kMinJacobianRange_m) {
    out.gradient = d / out.range_m;
    out.jacobian_valid = true;
  }
  return out;
}

}  // namespace uwb
