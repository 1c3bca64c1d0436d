// Frame airtime of the HRP UWB PHY (IEEE 802.15.4a/z) as the DW3000 sends it.
//
// T = [(Npre + Nsfd) * Csym + 21 * Cphr + Nrs * Cdata + Nsts * Csym] / 499.2 MHz
// with Csym = 496 chips (PRF16) or 508 (PRF64), Cphr/Cdata = 512 chips per bit at 850 kb/s or 64 at
// 6.8 Mb/s, Nrs = 8 * PSDU + 48 * ceil(8 * PSDU / 330) (Reed-Solomon parity), PSDU including the
// 2-byte FCS (shared/reference/dw3000-facts.md). The RMARKER (timestamp point) is at the end of the
// SFD: rmarker = (Npre + Nsfd) * Csym. Pure functions, thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "firmware/hal/radio.h"

namespace uwb::sim {

inline constexpr double kChipRateHz = 499.2e6;

struct FrameTiming {
  double shr_s = 0;      // preamble + SFD: frame start to RMARKER
  double phr_s = 0;      // PHY header
  double data_s = 0;     // PSDU with Reed-Solomon parity
  double sts_s = 0;      // STS (0 when off)
  double total_s = 0;    // whole frame, start of preamble to end of last bit
  int64_t rmarker_ps = 0;  // shr_s rounded to ps
  int64_t total_ps = 0;    // total_s rounded to ps
};

// OK for a combination the DW3000 supports (see hal::PhyConfig for the ranges).
Status ValidatePhy(const hal::PhyConfig& phy);

// Airtime of a frame with `psdu_bytes` (payload + 2-byte FCS). Precondition: ValidatePhy(phy).ok().
FrameTiming FrameAirtime(const hal::PhyConfig& phy, size_t psdu_bytes);

}  // namespace uwb::sim
