#include "firmware/sim/sim_ble.h"

#include <cstring>

namespace uwb::sim {

Status SimBle::Start(hal::BleGattHandler* handler) {
  if (handler == nullptr) return Status(StatusCode::kInvalidArgument, "ble: null handler");
  if (handler_ != nullptr) return Status(StatusCode::kFailedPrecondition, "ble: already started");
  handler_ = handler;
  connected_ = false;
  return Status::Ok();
}

void SimBle::Stop() {
  if (handler_ != nullptr && connected_) handler_->OnConnectionChanged(false);
  connected_ = false;
  handler_ = nullptr;
}

Status SimBle::Notify(uint16_t id, const uint8_t* data, size_t len) {
  if (!connected_) return Status(StatusCode::kFailedPrecondition, "ble: not connected");
  if (len > hal::kMaxGattValueBytes) return Status(StatusCode::kInvalidArgument, "ble: value too long");
  if (len != 0) std::memcpy(last_notify_.data(), data, len);
  last_notify_id_ = id;
  last_notify_size_ = len;
  ++notifications_;
  return Status::Ok();
}

Status SimBle::Connect() {
  if (!advertising()) return Status(StatusCode::kFailedPrecondition, "ble: not advertising");
  connected_ = true;
  handler_->OnConnectionChanged(true);
  return Status::Ok();
}

void SimBle::Disconnect() {
  if (!connected_) return;
  connected_ = false;
  handler_->OnConnectionChanged(false);
}

Result<size_t> SimBle::Read(uint16_t id, uint8_t* out, size_t capacity) {
  if (!connected_) return Status(StatusCode::kFailedPrecondition, "ble: not connected");
  const Result<size_t> n = handler_->OnRead(id, out, capacity);
  if (n.ok() && n.value() > capacity) return Status(StatusCode::kInternal, "ble: handler overran the buffer");
  return n;
}

Status SimBle::Write(uint16_t id, const uint8_t* data, size_t len) {
  if (!connected_) return Status(StatusCode::kFailedPrecondition, "ble: not connected");
  if (len > hal::kMaxGattValueBytes) return Status(StatusCode::kInvalidArgument, "ble: value too long");
  return handler_->OnWrite(id, data, len);
}

}  // namespace uwb::sim
