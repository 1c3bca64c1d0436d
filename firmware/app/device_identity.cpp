#include "firmware/app/device_identity.h"

#include <cstring>

namespace uwb {

Result<size_t> EncodeDeviceIdentity(const DeviceIdentity& id, std::span<uint8_t> out) {
  if (out.size() < kDeviceIdentityBytes) return Status(StatusCode::kResourceExhausted, "buffer");
  out[0] = 1;
  out[1] = id.welcomed ? 1 : 0;
  out[2] = static_cast<uint8_t>(id.short_address);
  out[3] = static_cast<uint8_t>(id.short_address >> 8);
  for (int i = 0; i < 4; ++i) out[size_t(4 + i)] = static_cast<uint8_t>(id.counter_epoch >> (8 * i));
  std::memcpy(&out[8], id.keys.public_key.data(), 32);
  std::memcpy(&out[40], id.keys.secret_key.data(), 32);
  return kDeviceIdentityBytes;
}

Status DecodeDeviceIdentity(std::span<const uint8_t> in, DeviceIdentity* out) {
  if (in.size() != kDeviceIdentityBytes || in[0] != 1 || in[1] > 1) {
    return Status(StatusCode::kDataLoss, "identity record malformed");
  }
  DeviceIdentity id;
  id.welcomed = in[1] == 1;
  id.short_address = static_cast<uint16_t>(in[2] | (in[3] << 8));
  for (int i = 0; i < 4; ++i) id.counter_epoch |= uint32_t{in[size_t(4 + i)]} << (8 * i);
  std::memcpy(id.keys.public_key.data(), &in[8], 32);
  std::memcpy(id.keys.secret_key.data(), &in[40], 32);
  *out = id;
  return Status::Ok();
}

}  // namespace uwb
