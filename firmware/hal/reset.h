// hal::Reset: the platform's board reset (the boot loader runs again and starts the boot slot).
//
// The firmware asks for a reset when an update must take effect (OTA_APPLY) or roll back. On
// hardware RequestReset() does not return (esp_restart()); on the simulator it schedules the reset
// and returns, and the caller must return to its event loop without touching the hal again.
//
// Threading: one execution context. No allocation.
#pragma once

namespace uwb::hal {

class Reset {
 public:
  virtual ~Reset() = default;
  virtual void RequestReset() = 0;
};

}  // namespace uwb::hal
