// RecordStore: one logical record (e.g. the board's config) kept as two CRC-protected copies with
// sequence numbers in a region of hal::Storage, so power loss at ANY byte of a Save() leaves the last
// good record readable.
//
// Layout of each of the two slots at `offset` and `offset + slot_bytes`:
//   0  u32  magic 0x46435755 ("UWCF")
//   4  u32  sequence number (the newest valid slot wins; serial-number comparison)
//   8  u32  payload length
//   12 u32  CRC-32 (IEEE) over bytes [4, 12) and the payload
//   16 ...  payload
// Save() writes the new copy (header, then payload; byte by byte in order, see hal/storage.h) over
// the OLDER slot; a torn copy fails its CRC and Load() falls back to the other one.
// CRCs are computed by streaming 32-byte reads: no buffer beyond the caller's, no heap.
// Threading: one execution context. Ownership: the storage is borrowed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "firmware/hal/storage.h"

namespace uwb {

inline constexpr size_t kRecordHeaderBytes = 16;

// CRC-32/ISO-HDLC (zlib's crc32): reflected polynomial 0xEDB88320, init and xorout 0xFFFFFFFF.
// Chain calls by passing the previous result as `crc`.
uint32_t Crc32(std::span<const uint8_t> data, uint32_t crc = 0);

class RecordStore {
 public:
  // REQUIRES: slot_bytes > kRecordHeaderBytes and offset + 2 * slot_bytes <= storage->Size().
  RecordStore(hal::Storage* storage, size_t offset, size_t slot_bytes)
      : storage_(storage), offset_(offset), slot_bytes_(slot_bytes) {}

  size_t max_payload() const { return slot_bytes_ - kRecordHeaderBytes; }

  // Copies the newest valid payload into `out`, returns its length. kNotFound when neither slot is
  // valid (factory-new), kResourceExhausted if `out` is too small.
  Result<size_t> Load(std::span<uint8_t> out) const;
  // Writes `payload` as the new newest record. kInvalidArgument if it exceeds max_payload(); the
  // storage's error (e.g. kUnavailable after a power loss) otherwise; the old record survives.
  Status Save(std::span<const uint8_t> payload);
  // Sequence number of the newest valid record (0 when none).
  uint32_t sequence() const;

 private:
  struct SlotInfo {
    bool valid = false;
    uint32_t seq = 0;
    uint32_t len = 0;
  };
  SlotInfo Inspect(int slot) const;
  int Newest(SlotInfo* info) const;  // -1 when none
  size_t SlotOffset(int slot) const { return offset_ + static_cast<size_t>(slot) * slot_bytes_; }

  hal::Storage* storage_;
  size_t offset_;
  size_t slot_bytes_;
};

}  // namespace uwb
