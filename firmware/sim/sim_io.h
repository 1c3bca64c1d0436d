// SimIo: hal::Io with inspectable LEDs and buttons a test or the uwbsim UI presses. Not thread-safe.
#pragma once

#include <vector>

#include "firmware/hal/io.h"

namespace uwb::sim {

class SimIo final : public hal::Io {
 public:
  explicit SimIo(int leds = 2, int buttons = 1)
      : leds_(static_cast<size_t>(leds), false), buttons_(static_cast<size_t>(buttons), false) {}

  int LedCount() const override { return static_cast<int>(leds_.size()); }
  void SetLed(int index, bool on) override {
    if (index >= 0 && index < LedCount()) leds_[static_cast<size_t>(index)] = on;
  }
  int ButtonCount() const override { return static_cast<int>(buttons_.size()); }
  bool ButtonPressed(int index) const override {
    return index >= 0 && index < ButtonCount() && buttons_[static_cast<size_t>(index)];
  }

  bool led(int index) const { return index >= 0 && index < LedCount() && leds_[static_cast<size_t>(index)]; }
  void SetButton(int index, bool pressed) {
    if (index >= 0 && index < ButtonCount()) buttons_[static_cast<size_t>(index)] = pressed;
  }

 private:
  std::vector<bool> leds_;
  std::vector<bool> buttons_;
};

}  // namespace uwb::sim
