// Received-power estimates from DW3000 receiver diagnostics (dBm).
//
// Formulas (shared/reference/dw3000-facts.md, after the DW1000 user manual and Qorvo's DW3000 API):
//   first-path level = 10 log10((F1^2 + F2^2 + F3^2) / N^2) - A + 6 * DGC     F = raw / 4 (2 frac bits)
//   received level   = 10 log10(C * K / N^2) - A + 6 * DGC                    K = 2^21 (DW3000 C0) or 2^17
// N = preamble accumulation count (PACC), C = channel impulse response power, A = 121.7 dB at PRF64,
// 113.8 dB at PRF16, DGC = DGC_DECISION (0..7). received - first_path below ~6 dB suggests LOS,
// above ~10 dB NLOS. Pure functions, thread-safe; double arithmetic on every build.
#pragma once

#include <cstdint>

#include "core/common/status.h"

namespace uwb {

enum class Prf : uint8_t { k16MHz, k64MHz };

struct RxDiagnostics {
  uint32_t fp_ampl1_raw = 0;        // F1, first-path amplitude point 1, 2 fractional bits
  uint32_t fp_ampl2_raw = 0;        // F2
  uint32_t fp_ampl3_raw = 0;        // F3
  uint32_t cir_power = 0;           // C
  uint32_t preamble_acc_count = 0;  // N
  uint8_t dgc_decision = 0;         // 0..7
  Prf prf = Prf::k64MHz;
  bool c0_silicon = true;           // DW3000 C0: K = 2^21 in the received level, else 2^17
};

// A in dB for the PRF: 121.7 (PRF64) or 113.8 (PRF16).
double RxLevelConstantDb(Prf prf);

// Both give kInvalidArgument when N == 0, DGC > 7, or the power terms are zero (log of 0).
Result<double> FirstPathLevelDbm(const RxDiagnostics& d);
Result<double> ReceivedLevelDbm(const RxDiagnostics& d);

// received - first-path level, dB (the NLOS indicator).
Result<double> ReceivedMinusFirstPathDb(const RxDiagnostics& d);

}  // namespace uwb
