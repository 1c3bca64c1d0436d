#include "core/estimation/nlos.h"

#include <cmath>

namespace uwb {

NlosAssessment AssessNlos(Scalar rx_minus_fp_db, const FilterSettings& settings) {
  NlosAssessment out;
  if (!std::isfinite(rx_minus_fp_db) || rx_minus_fp_db <= settings.nlos_inflate_db) return out;
  out.suspected = true;
  if (rx_minus_fp_db > settings.nlos_reject_db) {
    out.reject = true;
    out.sigma_scale = settings.nlos_max_inflation;
    return out;
  }
  const Scalar span = settings.nlos_reject_db - settings.nlos_inflate_db;  // > 0 here
  const Scalar frac = (rx_minus_fp_db - settings.nlos_inflate_db) / span;
  out.sigma_scale = 1 + (settings.nlos_max_inflation - 1) * frac;
  return out;
}

}  // namespace uwb
