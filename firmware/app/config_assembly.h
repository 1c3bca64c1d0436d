// ConfigAssembly: the parts of one multi-part ConfigPush revision (docs/protocol.md, "Multi-part
// ConfigPush"), collected until every part has arrived.
//
// Add() takes one decoded part (any order):
// - a part CheckConfigPart refuses: kInvalidArgument (its static message); an assembly of the same
//   revision is dropped;
// - a part of a revision older than the one being assembled: ignored (OK, not complete);
// - a part of a newer revision: the incomplete older assembly is dropped, the new one starts;
// - a part whose part_count differs from the revision's earlier parts: kInvalidArgument
//   ("part_count: differs between parts of the revision"), the assembly is dropped;
// - a part already held: ignored (a retransmission);
// - the last missing part: the slices must tile the table (part 0 at 0, each part starting where
//   the one before it ends), else kInvalidArgument ("anchors_offset: ..."); OK and *complete =
//   true otherwise: head() (part 0) and anchors() (the whole table) are the revision until the
//   next Add() or Reset().
// A single-part push (part_count 0 or 1) completes at once. Values of anchors and settings are
// not checked here (ConfigFromParts does).
// Memory: fixed (one ConfigPush, kMaxSiteAnchors anchors, per-part slices), no heap. Not
// thread-safe: one execution context.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "firmware/app/board_config.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

class ConfigAssembly {
 public:
  Status Add(const uwb_v1_ConfigPush& part, bool* complete);
  void Reset();

  // The revision being assembled (or just completed); 0: none.
  uint32_t revision() const { return revision_; }
  uint32_t parts_held() const;
  // Valid after Add() reported complete.
  const uwb_v1_ConfigPush& head() const { return head_; }
  std::span<const uwb_v1_AnchorConfig> anchors() const {
    return std::span<const uwb_v1_AnchorConfig>(anchors_.data(), anchor_count_);
  }

 private:
  struct Slice {
    bool held = false;
    uint8_t offset = 0;
    uint8_t count = 0;
  };
  uint32_t revision_ = 0;
  uint32_t part_count_ = 0;
  std::array<Slice, kMaxConfigParts> slices_{};
  uwb_v1_ConfigPush head_ = uwb_v1_ConfigPush_init_zero;
  std::array<uwb_v1_AnchorConfig, kMaxSiteAnchors> anchors_{};
  size_t anchor_count_ = 0;
};

}  // namespace uwb
