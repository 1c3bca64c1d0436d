#include "firmware/app/ble_config_codec.h"

#include <cmath>
#include <cstring>

#include <sodium.h>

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

Result<size_t> EncodeBleWifiRead(const BleWifi& w, std::span<uint8_t> out) {
  if (w.ssid_len > kBleMaxSsidBytes) return Bad("wifi: ssid longer than 32 bytes");
  const size_t n = 2u + w.ssid_len;
  if (out.size() < n) return Status(StatusCode::kResourceExhausted, "buffer too small");
  out[0] = w.ssid_len;
  std::memcpy(&out[1], w.ssid.data(), w.ssid_len);
  out[1 + w.ssid_len] = w.password_set ? 1 : 0;
  return n;
}

Status DecodeBleWifiWrite(std::span<const uint8_t> in, BleWifi* out) {
  if (in.empty()) return Bad("wifi: empty value");
  const size_t ssid = in[0];
  if (ssid == 0 || ssid > kBleMaxSsidBytes) return Bad("wifi: ssid length must be 1..32 bytes");
  if (in.size() < 2 + ssid) return Bad("wifi: value shorter than its ssid and password length");
  const size_t pw = in[1 + ssid];
  if (pw > kBleMaxPasswordBytes) return Bad("wifi: password longer than 64 bytes");
  if (in.size() != 2 + ssid + pw) return Bad("wifi: value length mismatch");
  BleWifi w;
  w.ssid_len = uint8_t(ssid);
  std::memcpy(w.ssid.data(), &in[1], ssid);
  w.password_len = uint8_t(pw);
  std::memcpy(w.password.data(), &in[2 + ssid], pw);
  w.password_set = pw > 0;
  if (std::memchr(w.ssid.data(), 0, ssid) != nullptr || std::memchr(w.password.data(), 0, pw) != nullptr) {
    return Bad("wifi: NUL byte in the ssid or password");
  }
  *out = w;
  return Status::Ok();
}

Result<size_t> EncodeBleReleaseKeys(const BleReleaseKeys& k, std::span<uint8_t> out) {
  if (k.count > kBleMaxReleaseKeys) return Bad("release keys: more than 2");
  const size_t n = 1 + 32u * k.count;
  if (out.size() < n) return Status(StatusCode::kResourceExhausted, "buffer too small");
  out[0] = k.count;
  for (size_t i = 0; i < k.count; ++i) std::memcpy(&out[1 + 32 * i], k.keys[i].data(), 32);
  return n;
}

Status DecodeBleReleaseKeys(std::span<const uint8_t> in, BleReleaseKeys* out) {
  if (in.empty()) return Bad("release keys: empty value");
  if (in[0] > kBleMaxReleaseKeys) return Bad("release keys: more than 2");
  if (in.size() != 1 + 32u * in[0]) return Bad("release keys: value length mismatch");
  BleReleaseKeys k;
  k.count = in[0];
  for (size_t i = 0; i < k.count; ++i) {
    std::memcpy(k.keys[i].data(), &in[1 + 32 * i], 32);
    if (crypto_core_ed25519_is_valid_point(k.keys[i].data()) != 1) {
      return Bad("release keys: not a valid Ed25519 public key (not on the curve, or of small order)");
    }
    if (i > 0 && k.keys[i] == k.keys[0]) return Bad("release keys: the same key twice");
  }
  *out = k;
  return Status::Ok();
}

Result<size_t> EncodeBleIdentity(const BleIdentity& id, std::span<uint8_t> out) {
  if (out.size() < kBleIdentityBytes) return Status(StatusCode::kResourceExhausted, "buffer too small");
  for (int i = 0; i < 8; ++i) out[size_t(i)] = uint8_t(id.device_id >> (8 * i));
  Put16(&out[8], id.hardware_revision);
  out[10] = uint8_t((id.has_key ? 1 : 0) | (id.window_open ? 2 : 0) | (id.staged ? 4 : 0));
  if (id.has_key) std::memcpy(&out[11], id.key.data(), 32);
  else std::memset(&out[11], 0, 32);
  return kBleIdentityBytes;
}

Status DecodeBleIdentity(std::span<const uint8_t> in, BleIdentity* out) {
  if (in.size() != kBleIdentityBytes) return Bad("identity value length mismatch");
  if ((in[10] & ~7u) != 0) return Bad("identity: unknown flags");
  BleIdentity id;
  for (int i = 7; i >= 0; --i) id.device_id = id.device_id << 8 | in[size_t(i)];
  id.hardware_revision = Get16(&in[8]);
  id.has_key = (in[10] & 1) != 0;
  id.window_open = (in[10] & 2) != 0;
  id.staged = (in[10] & 4) != 0;
  std::memcpy(id.key.data(), &in[11], 32);
  *out = id;
  return Status::Ok();
}

Result<size_t> BleConfigService::OnRead(uint16_t id, uint8_t* out, size_t capacity) {
  const std::span<uint8_t> buf(out, capacity);
  switch (id) {
    case kBleAnchorTable: return EncodeBleAnchorTable(target_->ReadAnchors(), buf);
    case kBleGateway: return EncodeBleGateway(edit_.has_gateway ? edit_.gateway : target_->ReadGateway(), buf);
    case kBleWifi: return EncodeBleWifiRead(edit_.has_wifi ? edit_.wifi : target_->ReadProvisioning().wifi, buf);
    case kBleReleaseKeys:
      return EncodeBleReleaseKeys(edit_.has_release_keys ? edit_.release_keys : target_->ReadProvisioning().release_keys, buf);
    case kBleIdentity: {
      BleIdentity identity = target_->ReadProvisioning().identity;
      identity.staged = edit_.has_gateway || edit_.has_wifi || edit_.has_release_keys;
      return EncodeBleIdentity(identity, buf);
    }
    case kBleCommit: {
      if (capacity < 1) return Status(StatusCode::kResourceExhausted, "buffer too small");
      out[0] = uint8_t((edit_.has_gateway ? 1 : 0) | (edit_.has_wifi ? 2 : 0) | (edit_.has_release_keys ? 4 : 0));
      return size_t{1};
    }
    default: return Status(StatusCode::kNotFound, "unknown characteristic");
  }
}

Status BleConfigService::StageWrite(uint16_t id, std::span<const uint8_t> in) {
  if (!target_->ReadProvisioning().identity.window_open) {
    return Status(StatusCode::kFailedPrecondition,
                  "provisioning window closed: the board is provisioned (use its serial console)");
  }
  switch (id) {
    case kBleGateway: {
      BleGatewayInfo g;
      if (Status s = DecodeBleGateway(in, &g); !s.ok()) return s;
      bool zero = true;
      for (uint8_t b : g.public_key) zero = zero && b == 0;
      if (zero) return Bad("gateway: the all-zero key is not a public key");
      edit_.gateway = g;
      edit_.has_gateway = true;
      return Status::Ok();
    }
    case kBleWifi: {
      BleWifi w;
      if (Status s = DecodeBleWifiWrite(in, &w); !s.ok()) return s;
      edit_.wifi = w;
      edit_.has_wifi = true;
      return Status::Ok();
    }
    case kBleReleaseKeys: {
      BleReleaseKeys k;
      if (Status s = DecodeBleReleaseKeys(in, &k); !s.ok()) return s;
      edit_.release_keys = k;
      edit_.has_release_keys = true;
      return Status::Ok();
    }
    default: {  // kBleCommit
      if (in.size() != 1 || in[0] > 1) return Bad("commit: write 1 (commit) or 0 (discard)");
      if (in[0] == 0) {
        edit_ = BleProvisioningEdit{};
        return Status::Ok();
      }
      if (!edit_.has_gateway && !edit_.has_wifi && !edit_.has_release_keys) {
        return Status(StatusCode::kFailedPrecondition, "commit: nothing staged");
      }
      const Status s = target_->CommitProvisioning(edit_);
      if (s.ok()) edit_ = BleProvisioningEdit{};
      return s;
    }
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
    case kBleGateway:
    case kBleWifi:
    case kBleReleaseKeys:
    case kBleCommit:
      return StageWrite(id, in);
    case kBleIdentity:
      return Status(StatusCode::kFailedPrecondition, "identity is read-only");
    default:
      return Status(StatusCode::kNotFound, "unknown characteristic");
  }
}

}  // namespace uwb
