#include "bringup_report.h"

#include <cstring>

namespace uwb::esp32 {

BlinkCode RadioBlinkCode(const Status& s) {
  const char* m = s.message();
  if (std::strstr(m, "IDLE_RC") != nullptr) return kBlinkNoChip;
  if (std::strstr(m, "DEV_ID") != nullptr) return kBlinkWrongDevId;
  if (std::strstr(m, "XTAL trim OTP") != nullptr) return kBlinkOtp;
  if (std::strstr(m, "PLL did not lock") != nullptr) return kBlinkPll;
  if (std::strstr(m, "PGF calibration") != nullptr) return kBlinkPgfCal;
  return kBlinkRadioOther;
}

}  // namespace uwb::esp32
