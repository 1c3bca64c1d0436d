// SimBootLoader: the boot loader (and so the watchdog / power reset) of one simulated board, for
// A/B firmware updates (issue 14).
//
// Reset() is what a reset does on the board before the firmware starts again:
//   1. the portable boot decision, BootLoaderSelect (firmware/app/boot_control.h): a trial image
//      boots once; a reset while it is still on trial, i.e. before the firmware confirmed it (the
//      watchdog, a power cut, or the firmware's own rollback request), boots the confirmed slot and
//      records ROLLED_BACK;
//   2. the flash switches to the chosen slot (SimFlash::Reboot);
//   3. the simulator conventions of the booted image apply. One so far: an image whose payload
//      starts with the ASCII bytes "UWBSIM:NO-RADIO" (kSimNoRadioMarker) boots with a radio that
//      does not come up (SimRadio::SetDown), so tests can make a trial image fail its health check.
//      Any other image (and the factory slot) boots with the radio up.
// The running firmware's version is the booted slot's image header's (SlotVersion), or the
// factory version when the slot has no header (the factory image in slot 0).
//
// Host-only. Not thread-safe. Ownership: flash, storage and radio are borrowed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "firmware/hal/storage.h"
#include "firmware/sim/sim_flash.h"
#include "firmware/sim/sim_radio.h"

namespace uwb::sim {

inline constexpr char kSimNoRadioMarker[] = "UWBSIM:NO-RADIO";

class SimBootLoader {
 public:
  // `boot_control_offset`: where the firmware keeps its boot control record in `storage`
  // (kBootControlStorageOffset for the Board).
  SimBootLoader(SimFlash* flash, hal::Storage* storage, size_t boot_control_offset, SimRadio* radio)
      : flash_(flash), storage_(storage), offset_(boot_control_offset), radio_(radio) {}

  // A board reset (see the top). Returns the slot booted.
  int Reset();
  uint32_t resets() const { return resets_; }

 private:
  SimFlash* flash_;
  hal::Storage* storage_;
  size_t offset_;
  SimRadio* radio_;
  uint32_t resets_ = 0;
};

}  // namespace uwb::sim
