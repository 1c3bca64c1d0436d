// Board settings (issue 13; docs/protocol.md, "Board settings"): the settings of one board the
// gateway sends in a BoardSettings downlink, today its own antenna delay (a tag's; an anchor's comes
// from its ConfigPush anchor table entry). Validation, the verdict, the ack, and the stored record.
//
// Stored record (a RecordStore payload, little-endian, version 1): u8 version = 1, u8 reserved = 0,
// u16 antenna_delay_ticks, u32 sequence; 8 bytes.
// Units: DW3000 ticks (15.65 ps). Pure functions, no heap; thread-safety: plain values.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/antenna_delay.h"
#include "core/common/status.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

inline constexpr size_t kBoardSettingsRecordBytes = 8;
inline constexpr size_t kBoardSettingsSlotBytes = 32;  // RecordStore slot (2 of them)

// What a board runs: the newest BoardSettings it applied (sequence 0: none, the provisioned delays).
struct BoardSettingsState {
  uint32_t sequence = 0;
  uint16_t antenna_delay_ticks = kDefaultAntennaDelayTicks;  // TX_ANTD and RX delay, ticks
};

// The verdict on `m` for a board holding `current` (checks in the order of docs/protocol.md):
// kUnavailable (an anchor: UNSUPPORTED), kInvalidArgument (sequence 0, delay > 65535), kFailedPrecondition
// (an older sequence, or the current one reused for another delay), OK. *changed is set when the
// verdict is OK and `m` differs from `current` (OK and unchanged: a retransmission, ack again).
// `next` receives the state to apply (unchanged on a refusal).
Status CheckBoardSettings(const uwb_v1_BoardSettings& m, const BoardSettingsState& current, bool is_anchor,
                          BoardSettingsState* next, bool* changed);

// The BoardSettingsAck for a verdict (ConfigResultOf; the message as error_detail, cut to fit).
uwb_v1_BoardSettingsAck BoardSettingsAckOf(uint32_t sequence, const Status& verdict);

// The stored record: Encode writes kBoardSettingsRecordBytes into `out` (kOutOfRange if smaller);
// Decode refuses (kDataLoss) a record of another length or version, or sequence 0.
Result<size_t> EncodeBoardSettings(const BoardSettingsState& s, std::span<uint8_t> out);
Status DecodeBoardSettings(std::span<const uint8_t> record, BoardSettingsState* out);

}  // namespace uwb
