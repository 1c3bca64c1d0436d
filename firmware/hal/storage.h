// hal::Storage: a small persistent byte region (EEPROM / NVS blob) for configuration records.
//
// The firmware lays out its own records on it (e.g. two CRC-protected copies with sequence numbers).
// Contract that makes power-loss tests meaningful: Write() programs the bytes one at a time in
// increasing address order; if power fails during a write, a prefix of the new bytes has landed and
// the rest hold their old values. There is no erase step and no wear levelling at this level.
//
// Threading: one execution context. No allocation; Write() may take milliseconds on hardware but
// the firmware calls it only between ranging rounds.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::hal {

class Storage {
 public:
  virtual ~Storage() = default;

  // Size of the region in bytes (fixed for the life of the object).
  virtual size_t Size() const = 0;
  // Reads len bytes at offset. kOutOfRange if [offset, offset + len) is outside the region.
  virtual Status Read(size_t offset, uint8_t* out, size_t len) const = 0;
  // Writes len bytes at offset, byte by byte in increasing order (see above). kOutOfRange if
  // outside; kUnavailable if power was lost during the write (some prefix may have landed).
  virtual Status Write(size_t offset, const uint8_t* data, size_t len) = 0;
};

}  // namespace uwb::hal
