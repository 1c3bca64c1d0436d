#include "firmware/app/config_assembly.h"

namespace uwb {

void ConfigAssembly::Reset() {
  revision_ = 0;
  part_count_ = 0;
  slices_ = {};
  anchor_count_ = 0;
}

uint32_t ConfigAssembly::parts_held() const {
  uint32_t n = 0;
  for (const Slice& s : slices_) n += s.held ? 1u : 0u;
  return n;
}

Status ConfigAssembly::Add(const uwb_v1_ConfigPush& part, bool* complete) {
  *complete = false;
  if (const Status v = CheckConfigPart(part); !v.ok()) {
    if (part.revision == revision_) Reset();
    return v;
  }
  const uint32_t count = part.part_count == 0 ? 1 : part.part_count;
  if (revision_ != 0 && part.revision < revision_) return Status::Ok();  // an older revision's part
  if (part.revision != revision_) {
    Reset();
    revision_ = part.revision;
    part_count_ = count;
  } else if (count != part_count_) {
    Reset();
    return Status(StatusCode::kInvalidArgument, "part_count: differs between parts of the revision");
  }
  Slice& slice = slices_[part.part];
  if (slice.held) return Status::Ok();  // retransmission
  slice = Slice{true, static_cast<uint8_t>(part.anchors_offset), static_cast<uint8_t>(part.anchors_count)};
  for (size_t i = 0; i < part.anchors_count; ++i) anchors_[part.anchors_offset + i] = part.anchors[i];
  if (part.part == 0) head_ = part;
  if (parts_held() < part_count_) return Status::Ok();
  size_t end = 0;
  for (uint32_t p = 0; p < part_count_; ++p) {
    if (slices_[p].offset != end) {
      Reset();
      return Status(StatusCode::kInvalidArgument, "anchors_offset: the parts' slices leave a gap or overlap");
    }
    end += slices_[p].count;
  }
  anchor_count_ = end;
  *complete = true;
  return Status::Ok();
}

}  // namespace uwb
