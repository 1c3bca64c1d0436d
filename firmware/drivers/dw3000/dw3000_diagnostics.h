// DW3000 diagnostics arithmetic (User Manual v1.1, 4.7.1-4.7.2; constants in dw3000_regs.h):
// received and first-path power from the CIA registers, and the clock offset from CIA_DIAG_0.
// Pure functions, thread-safe, no allocation.
#pragma once

#include <cstdint>

#include "firmware/hal/radio.h"

namespace uwb::drivers::dw3000 {

struct CiaReadings {
  uint32_t channel_area = 0;  // C: IP_DIAG_1.IPCHANNELAREA
  uint32_t f1 = 0, f2 = 0, f3 = 0;  // IP_DIAG_2..4 first-path amplitudes (2 fractional bits)
  uint32_t accumulated = 0;   // N: IP_DIAG_12.IPNACC (preamble symbols accumulated)
  uint32_t dgc_decision = 0;  // D: DGC_DBG.DGC_DECISION (0..7)
  uint32_t coe_ppm = 0;       // CIA_DIAG_0.COE_PPM, raw 13-bit two's complement
};

// rx = 10 log10(C * 2^21 / N^2) - A + 6 D, dBm; NaN if C or N is 0 (no diagnostics).
float RxPowerDbm(const CiaReadings& r, hal::Prf prf);
// fp = 10 log10((F1^2 + F2^2 + F3^2) / N^2) - A + 6 D with F / 4, dBm; NaN if N or the sum is 0.
float FirstPathPowerDbm(const CiaReadings& r, hal::Prf prf);
// Sender's clock offset relative to ours, ppm (hal sign), from the 13-bit COE_PPM field.
float ClockOffsetPpm(uint32_t coe_ppm_raw);

}  // namespace uwb::drivers::dw3000
