// TwrTiming: the reply delays and windows of the firmware's TWR exchanges, and the unit helpers.
//
// All delays are RMARKER to RMARKER in the clock of the board that waits (the responder's for its
// replies, the initiator's for the final), microseconds. Defaults fit PLEN128 / 6.8 Mb/s frames
// (a response frame is ~197 us on air, ~58 us of it after the RMARKER) and leave an MCU about 200 us
// between the end of a received frame and the start of its reply's preamble.
// Plain values; constexpr helpers; thread-safe.
#pragma once

#include <cstdint>

#include "core/time/device_time.h"

namespace uwb {

enum class RangingMethod : uint8_t {
  kSsTwr = 1,           // poll, response per anchor; clock-offset corrected
  kDsTwr = 2,           // poll, response, final, report per anchor (asymmetric DS-TWR)
  kOneToManyDsTwr = 3,  // one poll, N slotted responses, one final; timestamps piggybacked (N+2)
};

struct TwrTiming {
  uint16_t first_reply_us = 400;     // poll RX -> (first) response TX
  uint16_t slot_spacing_us = 250;    // one-to-many: between response slots
  uint16_t final_gap_us = 300;       // one-to-many: last response slot -> final TX
  uint16_t ds_final_reply_us = 400;  // DS-TWR: response RX -> final TX
  uint16_t rx_tail_us = 90;          // RMARKER -> end of a response frame, plus margin
  uint16_t report_timeout_us = 600;  // DS-TWR: final TX -> report received
};

inline constexpr double kDeviceTicksPerUs = kDeviceTicksPerSecond * 1e-6;

constexpr int64_t UsToDeviceTicks(double us) { return static_cast<int64_t>(us * kDeviceTicksPerUs); }
// Ticks to whole microseconds, rounded up, clamped at 0.
constexpr uint32_t DeviceTicksToUsCeil(int64_t ticks) {
  if (ticks <= 0) return 0;
  return static_cast<uint32_t>((static_cast<double>(ticks) / kDeviceTicksPerUs) + 0.999);
}

}  // namespace uwb
