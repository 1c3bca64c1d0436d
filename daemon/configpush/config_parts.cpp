#include "daemon/configpush/config_parts.h"

#include <string>

#include "core/protocol/frame_seal.h"
#include "daemon/configpush/site_config.h"
#include "firmware/app/board_config.h"

namespace uwb {
namespace {

bool Fits(const v1::ConfigPush& part) { return part.ByteSizeLong() + kDownlinkEnvelopeBytes <= kMaxSealedPayloadBytes; }

}  // namespace

static_assert(kMaxPushAnchors == kMaxSiteAnchors, "the gateway pushes a board's whole table");

Result<std::vector<v1::ConfigPush>> SplitConfigPush(const v1::ConfigPush& push) {
  const size_t n = size_t(push.anchors_size());
  if (n > kMaxSiteAnchors) {
    return Status(StatusCode::kInvalidArgument, "ConfigPush: " + std::to_string(n) + " anchors, more than the " +
                                                    std::to_string(kMaxSiteAnchors) + " of a board's table");
  }
  if (n <= kMaxPartAnchors && Fits(push)) return std::vector<v1::ConfigPush>{push};
  std::vector<v1::ConfigPush> parts;
  size_t next = 0;
  while (next < n || parts.empty()) {
    v1::ConfigPush part;
    if (parts.empty()) {
      part = push;
      part.clear_anchors();
    } else {
      part.set_revision(push.revision());
      part.set_anchors_offset(uint32_t(next));
    }
    part.set_part(uint32_t(parts.size()));
    part.set_part_count(uint32_t(kMaxConfigParts));  // the widest value while measuring
    size_t taken = 0;
    while (next + taken < n && taken < kMaxPartAnchors) {
      *part.add_anchors() = push.anchors(int(next + taken));
      if (!Fits(part)) {
        part.mutable_anchors()->RemoveLast();
        break;
      }
      ++taken;
    }
    if (taken == 0 && next < n) {
      return Status(StatusCode::kInvalidArgument, "ConfigPush: part " + std::to_string(parts.size()) +
                                                      " fits no anchor in one datagram (fewer site-bounds vertices)");
    }
    next += taken;
    parts.push_back(std::move(part));
    if (parts.size() > kMaxConfigParts) {
      return Status(StatusCode::kInvalidArgument, "ConfigPush: more than " + std::to_string(kMaxConfigParts) + " parts");
    }
  }
  for (v1::ConfigPush& p : parts) p.set_part_count(uint32_t(parts.size()));
  return parts;
}

}  // namespace uwb
