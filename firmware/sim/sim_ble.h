// SimBle: in-memory hal::BleTransport with the central's side for tests and uwbsim: Connect(),
// Read() and Write() call the firmware's BleGattHandler as a phone would; notifications are kept.
//
// Fixed size, no heap. Not thread-safe: the simulation thread (the firmware's context) only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "firmware/hal/ble.h"

namespace uwb::sim {

class SimBle final : public hal::BleTransport {
 public:
  // hal::BleTransport
  Status Start(hal::BleGattHandler* handler) override;
  void Stop() override;
  bool connected() const override { return connected_; }
  Status Notify(uint16_t id, const uint8_t* data, size_t len) override;

  // The central's side. Connect(): kFailedPrecondition unless advertising (started, not connected).
  bool advertising() const { return handler_ != nullptr && !connected_; }
  Status Connect();
  void Disconnect();
  // Reads characteristic `id` into out[0, capacity); kFailedPrecondition when not connected, else
  // the handler's answer.
  Result<size_t> Read(uint16_t id, uint8_t* out, size_t capacity);
  // Writes a whole value (at most kMaxGattValueBytes, else kInvalidArgument).
  Status Write(uint16_t id, const uint8_t* data, size_t len);

  // The last notification (id 0: none yet) and how many were sent.
  uint16_t last_notify_id() const { return last_notify_id_; }
  const uint8_t* last_notify_data() const { return last_notify_.data(); }
  size_t last_notify_size() const { return last_notify_size_; }
  uint32_t notifications() const { return notifications_; }

 private:
  hal::BleGattHandler* handler_ = nullptr;
  bool connected_ = false;
  uint16_t last_notify_id_ = 0;
  std::array<uint8_t, hal::kMaxGattValueBytes> last_notify_{};
  size_t last_notify_size_ = 0;
  uint32_t notifications_ = 0;
};

}  // namespace uwb::sim
