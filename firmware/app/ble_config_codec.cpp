#include "firmware/app/ble_config_codec.h"

#include <cmath>
#include <cstring>

namespace uwb {
namespace {

void Put16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v);
  p[1] = uint8_t(v >> 8);
}
void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
uint16_t Get16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
uint32_t Get32(const uint8_t* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}
constexpr int32_t kMaxMm = 10'000'000;  // 10 km

Status Bad(const char* why) { return Status(StatusCode::kInvalidArgument, why); }

Result<int32_t> ToMm(float m) {
  if (!std::isfinite(m) || std::fabs(m) * 1000.f > float(kMaxMm)) {
    return Status(StatusCode::kOutOfRange, "coordinate beyond 10 km");
  }
  return int32_t(std::lround(double(m) * 1000.0));
}

}  // namespace

Result<size_t> EncodeBleAnchorTable(const BleAnchorTable& t, std::span<uint8_t> out) {
  if (t.count > kMaxBleAnchors) return Bad("too many anchors for one BLE value");
  const size_t n = 1 + kBleAnchorEntryBytes * t.count;
  if (out.size() < n) return Status(StatusCode::kResourceExhausted, "buffer too small");
  out[0] = t.count;
  for (size_t i = 0; i < t.count; ++i) {
    const AnchorEntry& a = t.anchors[i];
    uint8_t* p = &out[1 + i * kBleAnchorEntryBytes];
    const Result<int32_t> x = ToMm(a.x_m), y = ToMm(a.y_m), z = ToMm(a.z_m);
    if (!x.ok() || !y.ok() || !z.ok()) return Status(StatusCode::kOutOfRange, "coordinate beyond 10 km");
    Put16(p, a.id);
    Put32(p + 2, uint32_t(x.value()));
    Put32(p + 6, uint32_t(y.value()));
    Put32(p + 10, uint32_t(z.value()));
    Put16(p + 14, a.antenna_delay_ticks);
  }
  return n;
}

Status DecodeBleAnchorTable(std::span<const uint8_t> in, BleAnchorTable* out) {
  if (in.empty()) return Bad("empty anchor table");
  const size_t count = in[0];
  if (count > kMaxBleAnchors) return Bad("too many anchors");
  if (in.size() != 1 + kBleAnchorEntryBytes * count) return Bad("anchor table length mismatch");
  BleAnchorTable t;
  t.count = uint8_t(count);
  for (size_t i = 0; i < count; ++i) {
    const uint8_t* p = &in[1 + i * kBleAnchorEntryBytes];
    AnchorEntry& a = t.anchors[i];
    a.id = Get16(p);
    if (a.id == 0 || a.id == 0xFFFF) return Bad("anchor id must be 1..65534");
    for (size_t j = 0; j < i; ++j) {
      if (t.anchors[j].id == a.id) return Bad("duplicate anchor id");
    }
    const int32_t mm[3] = {int32_t(Get32(p + 2)), int32_t(Get32(p + 6)), int32_t(Get32(p + 10))};
    for (int32_t v : mm) {
      if (v > kMaxMm || v < -kMaxMm) return Bad("coordinate beyond 10 km");
    }
    a.x_m = float(mm[0]) / 1000.f;
    a.y_m = float(mm[1]) / 1000.f;
    a.z_m = float(mm[2]) / 1000.f;
    a.antenna_delay_ticks = Get16(p + 14);
    a.range_bias_m = 0;
  }
  *out = t;
  return Status::Ok();
}

Result<size_t> EncodeBleGateway(const BleGatewayInfo& g, std::span<uint8_t> out) {
  if (out.size() < kBleGatewayBytes) return Status(StatusCode::kResourceExhausted, "buffer too small");
  std::memcpy(&out[0], g.endpoint.ipv4, 4);
  Put16(&out[4], g.endpoint.port);
  std::memcpy(&out[6], g.public_key.data(), 32);
  return kBleGatewayBytes;
}

Status DecodeBleGateway(std::span<const uint8_t> in, BleGatewayInfo* out) {
  if (in.size() != kBleGatewayBytes) return Bad("gateway value length mismatch");
  BleGatewayInfo g;
  std::memcpy(g.endpoint.ipv4, &in[0], 4);
  g.endpoint.port = Get16(&in[4]);
  if (g.endpoint.port == 0) return Bad("gateway port 0");
  std::memcpy(g.public_key.data(), &in[6], 32);
  *out = g;
  return Status::Ok();
}

Result<size_t> BleConfigService::OnRead(uint16_t id, uint8_t* out, size_t capacity) {
  const std::span<uint8_t> buf(out, capacity);
  switch (id) {
    case kBleAnchorTable: return EncodeBleAnchorTable(target_->ReadAnchors(), buf);
    case kBleGateway: return EncodeBleGateway(target_->ReadGateway(), buf);
    default: return Status(StatusCode::kNotFound, "unknown characteristic");
  }
}

Status BleConfigService::OnWrite(uint16_t id, const uint8_t* data, size_t len) {
  const std::span<const uint8_t> in(data, len);
  switch (id) {
    case kBleAnchorTable: {
      BleAnchorTable t;
      const Status s = DecodeBleAnchorTable(in, &t);
      return s.ok() ? target_->WriteAnchors(t) : s;
    }
    case kBleGateway: {
      BleGatewayInfo g;
      const Status s = DecodeBleGateway(in, &g);
      return s.ok() ? target_->WriteGateway(g) : s;
    }
    default:
      return Status(StatusCode::kNotFound, "unknown characteristic");
  }
}

}  // namespace uwb
