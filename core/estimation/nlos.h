// NLOS assessment from the DW3000 diagnostics: received minus first-path power, dB.
//
// A direct (LOS) path carries most of the received energy, so RX - FP stays small (Qorvo: below
// about 6 dB); multipath-dominated (NLOS) receptions show a large gap (above 10-12 dB) and a range
// biased long. With FilterSettings: at or below nlos_inflate_db the range keeps its sigma; between
// nlos_inflate_db and nlos_reject_db the sigma is scaled linearly from 1 to nlos_max_inflation; above
// nlos_reject_db the range is rejected. NaN (diagnostics unknown) means no test. Pure; thread-safe.
#pragma once

#include "core/common/scalar.h"
#include "core/estimation/filter_settings.h"

namespace uwb {

struct NlosAssessment {
  bool suspected = false;   // above nlos_inflate_db
  bool reject = false;      // above nlos_reject_db
  Scalar sigma_scale = 1;   // multiply the LOS range sigma by this
};

NlosAssessment AssessNlos(Scalar rx_minus_fp_db, const FilterSettings& settings);

}  // namespace uwb
