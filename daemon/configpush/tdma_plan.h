// TDMA planning of the ranging superframe: each approved tag gets its own slot, so tags never range
// at the same time (docs/architecture.md, "TDMA plan").
//
// Slot length: one ranging exchange of the configured method with `anchor_count` anchors, from the
// PHY's frame airtime plus the firmware's reply delays, plus a guard, rounded up to 100 us and at
// least `min_slot_us`:
//   frame airtime  = preamble (preamble_length + SFD symbols, ~1.0 us each at PRF 64, ~0.99 us at
//                    PRF 16) + PHR (21 bits) + 20-byte payload at the data rate
//   one-to-many    = poll + one response per anchor + final  -> (2 + N) frames
//   DS-TWR         = per anchor poll, response, final         -> 3 N frames
//   SS-TWR         = per anchor poll, response                -> 2 N frames
//   each frame also pays `turnaround_us` (the reply delay the responder schedules)
// Superframe: slot_count * slot_length, stretched to 1 / target_rate_hz when that is longer (the
// tags then rate at target_rate_hz); with too many tags for the target rate the superframe is the
// sum of the slots and the rate drops to 1 / superframe. Clamped to the firmware's 1 ms .. 10 s.
// Pure function; thread-safe.
#pragma once

#include <cstdint>

namespace uwb {

enum class TdmaMethod : uint8_t { kOneToManyDsTwr, kDsTwr, kSsTwr };

struct TdmaPhy {
  uint32_t preamble_length = 128;  // symbols
  uint32_t sfd_symbols = 8;
  bool prf_64 = true;
  bool data_rate_6m8 = true;       // false: 850 kb/s
};

struct TdmaInput {
  TdmaMethod method = TdmaMethod::kOneToManyDsTwr;
  TdmaPhy phy;
  uint32_t anchor_count = 4;
  uint32_t tag_count = 1;
  double target_rate_hz = 10;
  uint32_t min_slot_us = 2000;
  uint32_t turnaround_us = 400;
  uint32_t guard_us = 300;
};

struct TdmaPlan {
  uint32_t slot_length_us = 0;
  uint32_t slot_count = 0;          // max(tag_count, 1)
  uint32_t superframe_period_us = 0;
  double achieved_rate_hz = 0;      // per tag
};

double FrameAirtimeUs(const TdmaPhy& phy, uint32_t payload_bytes = 20);
TdmaPlan PlanTdma(const TdmaInput& in);

}  // namespace uwb
