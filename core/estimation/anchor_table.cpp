#include "core/estimation/anchor_table.h"

#include <cmath>

namespace uwb {

Result<uint16_t> AnchorTable::Add(uint32_t id, const Vector3& position, Scalar range_bias_m) {
  if (!position.allFinite() || !std::isfinite(range_bias_m)) {
    return Status(StatusCode::kInvalidArgument, "anchor position and range bias must be finite");
  }
  if (Find(id) != kNoAnchor) {
    return Status(StatusCode::kAlreadyExists, "anchor id already in the table");
  }
  if (size_ >= kMaxAnchors) {
    return Status(StatusCode::kResourceExhausted, "anchor table full (kMaxAnchors)");
  }
  Anchor& a = anchors_[size_];
  a.id = id;
  a.position = position;
  a.range_bias_m = range_bias_m;
  return static_cast<uint16_t>(size_++);
}

uint16_t AnchorTable::Find(uint32_t id) const {
  for (size_t i = 0; i < size_; ++i) {
    if (anchors_[i].id == id) return static_cast<uint16_t>(i);
  }
  return kNoAnchor;
}

}  // namespace uwb
