// hal::BleTransport: the BLE GATT transport of the board's configuration service.
//
// The platform owns the BLE stack and one GATT service; the firmware's portable codec handles the
// bytes of its characteristics through a BleGattHandler. A characteristic is named by a small id
// the service definition assigns (not an ATT handle).
//
// Threading: callbacks arrive on the firmware's execution context (the platform queues them),
// never concurrently with other firmware calls. No allocation; never blocks.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb::hal {

// Largest characteristic value exchanged (ATT MTU 247 minus 3 header bytes).
inline constexpr size_t kMaxGattValueBytes = 244;

class BleGattHandler {
 public:
  // A central reads characteristic `id`: write at most `capacity` bytes into `out`, return how many;
  // a non-OK Result rejects the read.
  virtual Result<size_t> OnRead(uint16_t id, uint8_t* out, size_t capacity) = 0;
  // A central writes `len` bytes to characteristic `id` (a whole value; long writes are reassembled
  // by the platform). A non-OK Status is returned to the central as an ATT error.
  virtual Status OnWrite(uint16_t id, const uint8_t* data, size_t len) = 0;
  virtual void OnConnectionChanged(bool connected) = 0;

 protected:
  ~BleGattHandler() = default;
};

class BleTransport {
 public:
  virtual ~BleTransport() = default;

  // Starts advertising the config service with `handler` (not owned; must outlive Stop()).
  virtual Status Start(BleGattHandler* handler) = 0;
  virtual void Stop() = 0;
  virtual bool connected() const = 0;
  // Notifies the connected central of a new value of `id` (copied). kFailedPrecondition when not
  // connected, kInvalidArgument if len > kMaxGattValueBytes.
  virtual Status Notify(uint16_t id, const uint8_t* data, size_t len) = 0;
};

}  // namespace uwb::hal
