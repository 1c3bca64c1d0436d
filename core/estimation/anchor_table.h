// AnchorTable: the surveyed anchors a tracker ranges against, in fixed storage.
//
// Frame: site frame, metres, z up. Anchors are addressed by a dense index [0, size()) assigned in
// insertion order; `id` is the caller's identifier (UWB short address on boards, a database id on the
// gateway, a row number for string ids in replay). Capacity is kMaxAnchors (compile-time; override
// with -DUWB_MAX_ANCHORS=N): 64 on the host and in firmware builds (UWB_MCU_FLAGS): the gateway's
// server estimator holds a whole site (e.g. the 40 anchors of a hall) and a tag its whole ConfigPush
// table (firmware/app/board_config.h kMaxSiteAnchors). No heap. Not thread-safe: a tracker reads it during Update(), so do not
// modify a table while a tracker that uses it is running on another thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/scalar.h"
#include "core/common/status.h"

#ifndef UWB_MAX_ANCHORS
#define UWB_MAX_ANCHORS 64
#endif

namespace uwb {

inline constexpr size_t kMaxAnchors = UWB_MAX_ANCHORS;
inline constexpr uint16_t kNoAnchor = 0xFFFF;

struct Anchor {
  uint32_t id = 0;
  Vector3 position = Vector3::Zero();  // site frame, metres
  // Known constant range bias of this anchor, metres (measured - true); subtracted from every range
  // to it when FilterSettings::use_anchor_bias is set. 0 when unknown.
  Scalar range_bias_m = 0;
};

class AnchorTable {
 public:
  // kAlreadyExists for a duplicate id, kResourceExhausted when full, kInvalidArgument for a
  // non-finite position.
  Result<uint16_t> Add(uint32_t id, const Vector3& position, Scalar range_bias_m = 0);
  // Index of `id`, or kNoAnchor.
  uint16_t Find(uint32_t id) const;
  void Clear() { size_ = 0; }

  size_t size() const { return size_; }
  // REQUIRES: index < size().
  const Anchor& at(uint16_t index) const { return anchors_[index]; }
  Anchor& at(uint16_t index) { return anchors_[index]; }

 private:
  std::array<Anchor, kMaxAnchors> anchors_{};
  size_t size_ = 0;
};

}  // namespace uwb
