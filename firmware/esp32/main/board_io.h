// BoardIo: hal::Io on the ESP32 board's LEDs and buttons (Kconfig: UWB_LED0_GPIO, UWB_LED1_GPIO,
// UWB_BUTTON0_GPIO; -1 = absent). LED 0 is the Board's (identify); LED 1, when wired, is the
// platform's fault LED. Buttons are active low (the DevKit's BOOT button on GPIO 0) and debounced:
// a level counts once it has been stable for kDebounceUs across polls.
// Also the bring-up blink code (docs/hardware.md, "First boot"): BlinkCode() flashes LED 0.
// Threading: one context (the firmware task).
#pragma once

#include <cstdint>

#include "firmware/hal/io.h"

namespace uwb::esp32 {

class BoardIo final : public hal::Io {
 public:
  static constexpr int64_t kDebounceUs = 20'000;

  void Init(int led0, int led1, int button0);

  int LedCount() const override { return led_count_; }
  void SetLed(int index, bool on) override;
  int ButtonCount() const override { return button_ >= 0 ? 1 : 0; }
  bool ButtonPressed(int index) const override;

  // Blocks for one round of the code: `count` short flashes of LED 0 (and LED 1 on), then a pause.
  void BlinkCode(int count);

 private:
  int leds_[2] = {-1, -1};
  int led_count_ = 0;
  int button_ = -1;
  mutable bool stable_ = false;
  mutable bool last_raw_ = false;
  mutable int64_t last_change_us_ = 0;
};

}  // namespace uwb::esp32
