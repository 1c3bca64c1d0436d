// hal::Flash: firmware image slots for over-the-air updates (A/B).
//
// NOR semantics: Erase() sets a whole slot to 0xFF; Write() can only clear bits (a byte becomes
// old & new), so a region must be erased before it is rewritten. MarkBoot() selects the slot the
// next reset boots from; the running slot never changes until then.
//
// Threading: one execution context. No allocation. Erase() may take a long time on hardware; the
// firmware calls it only when ranging is paused.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::hal {

class Flash {
 public:
  virtual ~Flash() = default;

  virtual int SlotCount() const = 0;         // >= 2
  virtual size_t SlotSize() const = 0;       // bytes per slot
  virtual int RunningSlot() const = 0;       // slot of the image executing now
  virtual int BootSlot() const = 0;          // slot the next reset boots

  // kInvalidArgument for a bad slot, kOutOfRange outside the slot, kFailedPrecondition to erase or
  // write the running slot.
  virtual Status Erase(int slot) = 0;
  virtual Status Write(int slot, size_t offset, const uint8_t* data, size_t len) = 0;
  virtual Status Read(int slot, size_t offset, uint8_t* out, size_t len) const = 0;
  virtual Status MarkBoot(int slot) = 0;
};

}  // namespace uwb::hal
