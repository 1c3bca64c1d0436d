// TagScheduleConfig: the per-tag part of a tag's configuration (TagSchedule, issue 12): its TDMA
// slot, its rate (frame divider / offset) and its anchor set, chosen by the gateway from the tag's
// position and applied without a new site-wide ConfigPush revision (docs/protocol.md).
//
// The anchor set names anchors of the running ConfigPush's anchor table by id; the tag ranges with
// the table's entries (positions, calibration), in the TagSchedule's order. An empty set means the
// whole table (the discovery round, tag_app.h). The copies of positions in the message are not
// used: the config revision the TagSchedule names fixes them.
//
// The tag keeps it in RAM only. Before the first one, after a reboot and after a ConfigPush with a
// new revision it has none and ranges as its ConfigPush says. TagScheduleFromProto() checks one
// message against the running config; the freshness rule of the sequence is the Board's, which holds
// the last applied sequence (board.h).
//
// Units: microseconds. Fixed size, no heap; pure functions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "firmware/app/board_config.h"
#include "firmware/app/twr_timing.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

inline constexpr size_t kMaxScheduleAnchors = 8;  // = TagSchedule.anchors max_count
// The largest encoded TagSchedule (nanopb's bound: 8 anchors, every schedule field).
inline constexpr size_t kMaxTagScheduleBytes = uwb_v1_TagSchedule_size;

struct TagScheduleConfig {
  uint32_t config_revision = 0;  // the ConfigPush revision it belongs to
  uint32_t sequence = 0;         // per tag, from the gateway
  TdmaSchedule schedule;         // this tag's slot and rate (superframe as in the ConfigPush)
  uint8_t anchor_count = 0;      // 0 = the whole anchor table (discovery), else 1..8
  std::array<uint8_t, kMaxScheduleAnchors> anchors{};  // indices into BoardConfig::anchors, poll order

  friend bool operator==(const TagScheduleConfig&, const TagScheduleConfig&) = default;
};

// Checks `in` against `running` (the config the tag runs, or the one it applies after the round in
// flight) and writes `*out` only when every rule holds:
//   - config_revision == running.revision (and running has one), else kFailedPrecondition (STALE)
//     "config_revision: not the running config";
//   - schedule present ("schedule: missing") and valid as in a ConfigPush (ScheduleFromProto:
//     "schedule.slot_index: >= slot_count", "schedule.slot_length_us: slots exceed the superframe",
//     ...); frame_divider 1..100 ("schedule.frame_divider: must be 1..100"; unlike a ConfigPush, 0
//     is refused: the gateway always sets it), frame_offset < frame_divider; method UNSPECIFIED or
//     the running one ("schedule.method: differs from the ConfigPush's"); superframe_period_us the
//     running one ("schedule.superframe_period_us: differs from the ConfigPush's");
//   - at most 8 anchors ("anchors: more than 8"), each in the running anchor table ("anchors.id:
//     not in the anchor table"), none twice ("anchors.id: duplicate");
//   - the anchors fit the slot: count <= MaxAnchorsForSlot(method, timing, slot_length_us)
//     ("anchors: more than the slot fits"). An empty set is not checked (the tag picks what fits).
// Every other failure is kInvalidArgument (INVALID) with that static message.
Status TagScheduleFromProto(const uwb_v1_TagSchedule& in, const BoardConfig& running,
                            const TwrTiming& timing, TagScheduleConfig* out);

// The TagScheduleAck for a verdict (ConfigResultOf: OK -> APPLIED, kFailedPrecondition -> STALE,
// kInvalidArgument -> INVALID, else UNSUPPORTED; the verdict's message as error_detail, cut to
// fit).
uwb_v1_TagScheduleAck TagScheduleAckOf(uint32_t sequence, const Status& verdict);

// nanopb encode/decode of a TagSchedule into caller buffers (tests, tools).
Result<size_t> EncodeTagSchedule(const uwb_v1_TagSchedule& in, std::span<uint8_t> out);
Status DecodeTagSchedule(std::span<const uint8_t> in, uwb_v1_TagSchedule* out);

}  // namespace uwb
