// hal::Io: status LEDs and push buttons.
//
// Threading: one execution context. No allocation, never blocks. Buttons are polled (debounced by
// the platform); the firmware polls them from its event loop.
#pragma once

#include <cstdint>

namespace uwb::hal {

class Io {
 public:
  virtual ~Io() = default;

  virtual int LedCount() const = 0;
  // Out-of-range indices are ignored.
  virtual void SetLed(int index, bool on) = 0;

  virtual int ButtonCount() const = 0;
  // True while the button is held; false for an out-of-range index.
  virtual bool ButtonPressed(int index) const = 0;
};

}  // namespace uwb::hal
