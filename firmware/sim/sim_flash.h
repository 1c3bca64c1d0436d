// SimFlash: in-memory hal::Flash with NOR semantics (erase to 0xFF, writes AND bits in).
//
// Reboot() models a reset: the running slot becomes the boot slot. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "firmware/hal/flash.h"

namespace uwb::sim {

class SimFlash final : public hal::Flash {
 public:
  SimFlash(int slots = 2, size_t slot_size = 64 * 1024, int running_slot = 0);

  int SlotCount() const override { return static_cast<int>(slots_.size()); }
  size_t SlotSize() const override { return slot_size_; }
  int RunningSlot() const override { return running_; }
  int BootSlot() const override { return boot_; }
  Status Erase(int slot) override;
  Status Write(int slot, size_t offset, const uint8_t* data, size_t len) override;
  Status Read(int slot, size_t offset, uint8_t* out, size_t len) const override;
  Status MarkBoot(int slot) override;

  void Reboot() { running_ = boot_; }
  // Re-manufactures the flash: every slot erased to `slot_size` bytes, slot 0 running and booting
  // (the factory image, which carries no image header). For uwbsim --flash-slot-kib.
  void Format(size_t slot_size);

 private:
  Status Check(int slot, size_t offset, size_t len) const;

  size_t slot_size_;
  std::vector<std::vector<uint8_t>> slots_;
  int running_;
  int boot_;
};

}  // namespace uwb::sim
