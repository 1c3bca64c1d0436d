#include "firmware/app/tag_schedule.h"

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/common/c_string.h"
#include "firmware/app/npb_enum.h"
#include "firmware/app/tdma.h"

namespace uwb {
namespace {

Status Invalid(const char* detail) { return Status(StatusCode::kInvalidArgument, detail); }

}  // namespace

Status TagScheduleFromProto(const uwb_v1_TagSchedule& in, const BoardConfig& running,
                            const TwrTiming& timing, TagScheduleConfig* out) {
  if (running.revision == 0 || in.config_revision != running.revision) {
    return Status(StatusCode::kFailedPrecondition, "config_revision: not the running config");
  }
  if (!in.has_schedule) return Invalid("schedule: missing");
  TagScheduleConfig c;
  c.config_revision = in.config_revision;
  c.sequence = in.sequence;
  if (in.schedule.frame_divider == 0 || in.schedule.frame_divider > kMaxFrameDivider) {
    return Invalid("schedule.frame_divider: must be 1..100");
  }
  RangingMethod method = running.method;
  if (const Status v = ScheduleFromProto(in.schedule, &method, &c.schedule); !v.ok()) return v;
  if (NpbEnumValue(in.schedule.method) != uwb_v1_RangingMethod_RANGING_METHOD_UNSPECIFIED &&
      method != running.method) {
    return Invalid("schedule.method: differs from the ConfigPush's");
  }
  if (c.schedule.superframe_period_us != running.schedule.superframe_period_us) {
    return Invalid("schedule.superframe_period_us: differs from the ConfigPush's");
  }
  if (in.anchors_count > kMaxScheduleAnchors) return Invalid("anchors: more than 8");
  c.anchor_count = static_cast<uint8_t>(in.anchors_count);
  for (size_t i = 0; i < in.anchors_count; ++i) {
    const uint32_t id = in.anchors[i].id;
    const int index = id == 0 || id > 0xFFFE ? -1 : running.FindAnchor(static_cast<uint16_t>(id));
    if (index < 0) return Invalid("anchors.id: not in the anchor table");
    for (size_t j = 0; j < i; ++j) {
      if (in.anchors[j].id == id) return Invalid("anchors.id: duplicate");
    }
    c.anchors[i] = static_cast<uint8_t>(index);
  }
  if (c.anchor_count > MaxAnchorsForSlot(running.method, timing, c.schedule.slot_length_us)) {
    return Invalid("anchors: more than the slot fits");
  }
  *out = c;
  return Status::Ok();
}

uwb_v1_TagScheduleAck TagScheduleAckOf(uint32_t sequence, const Status& verdict) {
  uwb_v1_TagScheduleAck a = uwb_v1_TagScheduleAck_init_zero;
  a.sequence = sequence;
  a.result = ConfigResultOf(verdict);
  CopyCString(a.error_detail, verdict.message());
  return a;
}

Result<size_t> EncodeTagSchedule(const uwb_v1_TagSchedule& in, std::span<uint8_t> out) {
  pb_ostream_t os = pb_ostream_from_buffer(out.data(), out.size());
  if (!pb_encode(&os, uwb_v1_TagSchedule_fields, &in)) {
    return Status(StatusCode::kResourceExhausted, "tag schedule does not fit");
  }
  return os.bytes_written;
}

Status DecodeTagSchedule(std::span<const uint8_t> in, uwb_v1_TagSchedule* out) {
  *out = uwb_v1_TagSchedule_init_zero;
  pb_istream_t is = pb_istream_from_buffer(in.data(), in.size());
  if (!pb_decode(&is, uwb_v1_TagSchedule_fields, out)) {
    return Status(StatusCode::kDataLoss, "tag schedule does not decode");
  }
  return Status::Ok();
}

}  // namespace uwb
