#include "firmware/app/board_settings.h"

#include "core/common/c_string.h"
#include "firmware/app/board_config.h"

namespace uwb {

Status CheckBoardSettings(const uwb_v1_BoardSettings& m, const BoardSettingsState& current, bool is_anchor,
                          BoardSettingsState* next, bool* changed) {
  *changed = false;
  if (is_anchor) {
    return Status(StatusCode::kUnavailable, "role: an anchor takes its delay from its anchor table entry");
  }
  if (m.sequence == 0) return Status(StatusCode::kInvalidArgument, "sequence: must be >= 1");
  if (m.antenna_delay_ticks > 0xFFFF) return Status(StatusCode::kInvalidArgument, "antenna_delay_ticks: above 65535");
  const uint16_t delay = m.antenna_delay_ticks == 0 ? kDefaultAntennaDelayTicks : uint16_t(m.antenna_delay_ticks);
  if (current.sequence != 0 && m.sequence < current.sequence) {
    return Status(StatusCode::kFailedPrecondition, "sequence: older than the stored one");
  }
  if (current.sequence != 0 && m.sequence == current.sequence) {
    if (delay != current.antenna_delay_ticks) {
      return Status(StatusCode::kFailedPrecondition, "sequence: reused for another delay");
    }
    return Status::Ok();  // a retransmission: ack again, nothing to apply
  }
  next->sequence = m.sequence;
  next->antenna_delay_ticks = delay;
  *changed = true;
  return Status::Ok();
}

uwb_v1_BoardSettingsAck BoardSettingsAckOf(uint32_t sequence, const Status& verdict) {
  uwb_v1_BoardSettingsAck a = uwb_v1_BoardSettingsAck_init_zero;
  a.sequence = sequence;
  a.result = ConfigResultOf(verdict);
  CopyCString(a.error_detail, verdict.message());
  return a;
}

Result<size_t> EncodeBoardSettings(const BoardSettingsState& s, std::span<uint8_t> out) {
  if (out.size() < kBoardSettingsRecordBytes) return Status(StatusCode::kOutOfRange, "board settings record: buffer too small");
  out[0] = 1;
  out[1] = 0;
  out[2] = uint8_t(s.antenna_delay_ticks & 0xFF);
  out[3] = uint8_t(s.antenna_delay_ticks >> 8);
  for (int i = 0; i < 4; ++i) out[size_t(4 + i)] = uint8_t(s.sequence >> (8 * i));
  return kBoardSettingsRecordBytes;
}

Status DecodeBoardSettings(std::span<const uint8_t> r, BoardSettingsState* out) {
  if (r.size() != kBoardSettingsRecordBytes || r[0] != 1) {
    return Status(StatusCode::kDataLoss, "board settings record: unknown length or version");
  }
  BoardSettingsState s;
  s.antenna_delay_ticks = uint16_t(r[2] | (r[3] << 8));
  s.sequence = uint32_t(r[4]) | uint32_t(r[5]) << 8 | uint32_t(r[6]) << 16 | uint32_t(r[7]) << 24;
  if (s.sequence == 0) return Status(StatusCode::kDataLoss, "board settings record: sequence 0");
  *out = s;
  return Status::Ok();
}

}  // namespace uwb
