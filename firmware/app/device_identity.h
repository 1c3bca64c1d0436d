// DeviceIdentity: what a board keeps about itself across reboots besides its config: its X25519
// key pair (generated once, on first boot), whether the gateway welcomed it and with which short
// address, and the message-counter epoch (bumped and persisted at every boot before anything is
// sent, so sealed-frame counters never repeat: counter = epoch << 32 | n).
//
// Serialised as a fixed 72-byte little-endian record (version 1) for a RecordStore:
//   0 u8 version | 1 u8 flags (bit 0 welcomed) | 2 u16 short address | 4 u32 counter epoch |
//   8 32 public key | 40 32 secret key
// Pure functions; no heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"

namespace uwb {

inline constexpr size_t kDeviceIdentityBytes = 72;

struct DeviceIdentity {
  bool welcomed = false;
  uint16_t short_address = 0;
  uint32_t counter_epoch = 0;
  KeyPair keys;
};

// Writes kDeviceIdentityBytes; kResourceExhausted if `out` is shorter.
Result<size_t> EncodeDeviceIdentity(const DeviceIdentity& id, std::span<uint8_t> out);
// kDataLoss for a wrong size or version.
Status DecodeDeviceIdentity(std::span<const uint8_t> in, DeviceIdentity* out);

}  // namespace uwb
