// TDMA planning of the ranging superframe: each approved tag gets its own slot, so tags never range
// at the same time (docs/architecture.md, "TDMA plan").
//
// Slot length: one ranging exchange of the configured method with `anchor_count` anchors, plus a
// guard for clock error between boards (`guard_us`), rounded up to 100 us and at least
// `min_slot_us`. The exchange is the longer of
//   - what the firmware's round occupies with its reply delays (firmware/app/tdma.h
//     ExchangeDurationUs with the default TwrTiming: one-to-many 200 + first reply 400 + final gap
//     300 + 250 per further anchor us; the boards check their slot with the same rule), and
//   - the frames' own airtime back to back, for PHYs whose frames outlast those delays:
//     frame airtime = preamble (preamble_length + SFD symbols, ~1.0 us each at PRF 64, ~0.99 us at
//     PRF 16) + PHR (21 bits) + 20-byte payload at the data rate; one-to-many (2 + N) frames,
//     DS-TWR 3 N, SS-TWR 2 N.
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
