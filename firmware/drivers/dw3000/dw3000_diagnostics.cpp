#include "firmware/drivers/dw3000/dw3000_diagnostics.h"

#include <cmath>
#include <limits>

#include "firmware/drivers/dw3000/dw3000_regs.h"

namespace uwb::drivers::dw3000 {
namespace {

double PowerA(hal::Prf prf) {
  return prf == hal::Prf::k64MHz ? regs::kPowerAPrf64 : regs::kPowerAPrf16;
}

}  // namespace

float RxPowerDbm(const CiaReadings& r, hal::Prf prf) {
  if (r.channel_area == 0 || r.accumulated == 0) return std::numeric_limits<float>::quiet_NaN();
  const double n = static_cast<double>(r.accumulated);
  const double v = static_cast<double>(r.channel_area) * regs::kPowerCScale / (n * n);
  return static_cast<float>(10.0 * std::log10(v) - PowerA(prf) +
                            regs::kPowerDgcStepDb * static_cast<double>(r.dgc_decision));
}

float FirstPathPowerDbm(const CiaReadings& r, hal::Prf prf) {
  const double f1 = r.f1 / regs::kFpAmpFractionScale;
  const double f2 = r.f2 / regs::kFpAmpFractionScale;
  const double f3 = r.f3 / regs::kFpAmpFractionScale;
  const double sum = f1 * f1 + f2 * f2 + f3 * f3;
  if (sum <= 0 || r.accumulated == 0) return std::numeric_limits<float>::quiet_NaN();
  const double n = static_cast<double>(r.accumulated);
  return static_cast<float>(10.0 * std::log10(sum / (n * n)) - PowerA(prf) +
                            regs::kPowerDgcStepDb * static_cast<double>(r.dgc_decision));
}

float ClockOffsetPpm(uint32_t coe_ppm_raw) {
  int32_t v = static_cast<int32_t>(coe_ppm_raw & regs::kCoePpmMask);
  if ((coe_ppm_raw & regs::kCoePpmSignBit) != 0) v -= static_cast<int32_t>(regs::kCoePpmMask + 1);
  return static_cast<float>(static_cast<double>(v) * regs::kCoePpmLsb);
}

}  // namespace uwb::drivers::dw3000
