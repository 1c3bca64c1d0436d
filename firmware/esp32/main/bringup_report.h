// What the board shows for a failed start: a blink code on LED 0 per failure, matched from the
// Status the DW3000 driver's bring-up returns (its messages name the step, see
// firmware/drivers/dw3000/dw3000_bringup.cpp). The table is docs/hardware.md, "First boot".
#pragma once

#include "core/common/status.h"

namespace uwb::esp32 {

enum BlinkCode : int {
  kBlinkNoChip = 1,         // "bring-up: IDLE_RC not reached ..." (no SPI answer, reset held)
  kBlinkWrongDevId = 2,     // "bring-up: DEV_ID read ..." (not a DW3000, or SPI garbled)
  kBlinkOtp = 3,            // "bring-up: XTAL trim OTP read ..."
  kBlinkPll = 4,            // "bring-up: PLL did not lock ..."
  kBlinkPgfCal = 5,         // "bring-up: RX PGF calibration ..."
  kBlinkRadioOther = 6,     // any other radio failure (SPI bus error, ...)
  kBlinkBoardBoot = 7,      // Board::Boot() failed (storage, keys, flash slots, BLE)
  kBlinkPlatform = 8,       // an ESP-IDF driver did not initialise (SPI bus, GPIO, NVS, timer)
};

BlinkCode RadioBlinkCode(const Status& radio_status);

}  // namespace uwb::esp32
