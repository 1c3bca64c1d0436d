#include "firmware/app/provisioning.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace uwb {
namespace {

constexpr uint8_t kRecordVersion = 1;
constexpr uint8_t kFlagAnchor = 1;
constexpr uint8_t kFlagGateway = 2;

void Put16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
uint16_t Get16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

// A string field: length byte then `cap` bytes (unused ones zero).
void PutString(uint8_t* p, const char* s, size_t cap) {
  const size_t n = strnlen(s, cap);
  p[0] = static_cast<uint8_t>(n);
  std::memset(p + 1, 0, cap);
  std::memcpy(p + 1, s, n);
}
bool GetString(const uint8_t* p, size_t cap, char* out) {
  if (p[0] > cap) return false;
  std::memcpy(out, p + 1, p[0]);
  out[p[0]] = '\0';
  return std::memchr(out, '\0', p[0]) == nullptr;  // no NUL inside the string
}

// A whitespace-free token of the line; `pos` advances past it and one separating space.
struct Tokens {
  const char* s;
  size_t len;
  size_t pos = 0;
  bool Next(const char** tok, size_t* n) {
    while (pos < len && s[pos] == ' ') ++pos;
    if (pos >= len) return false;
    *tok = s + pos;
    size_t start = pos;
    while (pos < len && s[pos] != ' ') ++pos;
    *n = pos - start;
    return true;
  }
  bool AtEnd() {
    while (pos < len && s[pos] == ' ') ++pos;
    return pos >= len;
  }
};

bool Is(const char* tok, size_t n, const char* word) {
  return n == std::strlen(word) && std::memcmp(tok, word, n) == 0;
}

bool ParseUnsigned(const char* tok, size_t n, uint64_t max, uint64_t* out) {
  if (n == 0 || n > 20) return false;
  uint64_t v = 0;
  for (size_t i = 0; i < n; ++i) {
    if (tok[i] < '0' || tok[i] > '9') return false;
    const uint64_t d = static_cast<uint64_t>(tok[i] - '0');
    if (v > (max - d) / 10) return false;
    v = v * 10 + d;
  }
  *out = v;
  return true;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool ParseHexBytes(const char* tok, size_t n, uint8_t* out, size_t bytes) {
  if (n != 2 * bytes) return false;
  for (size_t i = 0; i < bytes; ++i) {
    const int hi = HexDigit(tok[2 * i]);
    const int lo = HexDigit(tok[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    out[i] = static_cast<uint8_t>(hi << 4 | lo);
  }
  return true;
}

// "A.B.C.D:PORT", port 1..65535.
bool ParseEndpoint(const char* tok, size_t n, hal::UdpEndpoint* out) {
  hal::UdpEndpoint ep;
  size_t i = 0;
  for (int part = 0; part < 4; ++part) {
    const size_t start = i;
    while (i < n && tok[i] >= '0' && tok[i] <= '9') ++i;
    uint64_t v = 0;
    if (!ParseUnsigned(tok + start, i - start, 255, &v)) return false;
    ep.ipv4[part] = static_cast<uint8_t>(v);
    const char sep = part < 3 ? '.' : ':';
    if (i >= n || tok[i] != sep) return false;
    ++i;
  }
  uint64_t port = 0;
  if (!ParseUnsigned(tok + i, n - i, 65535, &port) || port == 0) return false;
  ep.port = static_cast<uint16_t>(port);
  *out = ep;
  return true;
}

ConsoleReply Reply(ConsoleAction action, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
ConsoleReply Reply(ConsoleAction action, const char* fmt, ...) {
  ConsoleReply r;
  r.action = action;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(r.text.data(), r.text.size(), fmt, args);
  va_end(args);
  return r;
}

ConsoleReply Show(const ProvisioningRecord& rec) {
  const BoardProvisioning& b = rec.board;
  char gw[24] = "none";
  if (b.has_gateway) {
    std::snprintf(gw, sizeof gw, "%u.%u.%u.%u:%u", b.gateway.ipv4[0], b.gateway.ipv4[1],
                  b.gateway.ipv4[2], b.gateway.ipv4[3], b.gateway.port);
  }
  bool key_set = false;
  for (uint8_t byte : b.gateway_public_key) key_set = key_set || byte != 0;
  const KeyFingerprint fp = FingerprintOf(b.gateway_public_key);
  return Reply(ConsoleAction::kNone,
               "ok device_id=%016llx role=%s short=%u pan=0x%04X antenna_delay=%u/%u gateway=%s "
               "gateway_key=%s wifi_ssid=%s wifi_password=%s",
               static_cast<unsigned long long>(b.device_id), b.is_anchor ? "anchor" : "tag",
               b.short_address, b.pan, b.tx_antenna_delay_ticks, b.rx_antenna_delay_ticks, gw,
               key_set ? fp.data() : "unset", rec.wifi_ssid[0] != '\0' ? rec.wifi_ssid.data() : "unset",
               rec.wifi_password[0] != '\0' ? "set" : "unset");
}

ConsoleReply Set(Tokens& t, ProvisioningRecord* rec) {
  const char* key = nullptr;
  size_t kn = 0;
  if (!t.Next(&key, &kn)) return Reply(ConsoleAction::kNone, "error set: missing field name");
  const char* v = nullptr;
  size_t vn = 0;
  const bool has_value = t.Next(&v, &vn);
  const char* v2 = nullptr;
  size_t vn2 = 0;
  const bool has_second = t.Next(&v2, &vn2);
  const bool two = Is(key, kn, "antenna_delay");
  if (has_second && !two) return Reply(ConsoleAction::kNone, "error set %.*s: one value expected", int(kn), key);
  if (two && !t.AtEnd()) return Reply(ConsoleAction::kNone, "error set antenna_delay: two values expected");
  const bool clearable = Is(key, kn, "wifi_password");
  if (!has_value && !clearable) return Reply(ConsoleAction::kNone, "error set %.*s: missing value", int(kn), key);
  BoardProvisioning& b = rec->board;
  uint64_t n = 0;
  if (Is(key, kn, "role")) {
    if (Is(v, vn, "anchor")) b.is_anchor = true;
    else if (Is(v, vn, "tag")) b.is_anchor = false;
    else return Reply(ConsoleAction::kNone, "error set role: \"%.*s\" is not anchor or tag", int(vn), v);
  } else if (Is(key, kn, "device_id")) {
    uint8_t bytes[8];
    if (!ParseHexBytes(v, vn, bytes, 8)) {
      return Reply(ConsoleAction::kNone, "error set device_id: \"%.*s\" is not 16 hex digits", int(vn), v);
    }
    b.device_id = 0;
    for (uint8_t byte : bytes) b.device_id = b.device_id << 8 | byte;
  } else if (Is(key, kn, "short") || Is(key, kn, "pan")) {
    if (!ParseUnsigned(v, vn, 65535, &n)) {
      return Reply(ConsoleAction::kNone, "error set %.*s: \"%.*s\" is not 0..65535", int(kn), key, int(vn), v);
    }
    (Is(key, kn, "pan") ? b.pan : b.short_address) = static_cast<uint16_t>(n);
  } else if (two) {
    uint64_t rx = 0;
    if (!has_second || !ParseUnsigned(v, vn, 65535, &n) || !ParseUnsigned(v2, vn2, 65535, &rx)) {
      return Reply(ConsoleAction::kNone, "error set antenna_delay: want <tx> <rx>, each 0..65535 ticks");
    }
    b.tx_antenna_delay_ticks = static_cast<uint16_t>(n);
    b.rx_antenna_delay_ticks = static_cast<uint16_t>(rx);
  } else if (Is(key, kn, "gateway")) {
    if (Is(v, vn, "none")) {
      b.has_gateway = false;
      b.gateway = hal::UdpEndpoint{};
    } else if (ParseEndpoint(v, vn, &b.gateway)) {
      b.has_gateway = true;
    } else {
      return Reply(ConsoleAction::kNone, "error set gateway: \"%.*s\" is not A.B.C.D:PORT (port 1..65535)", int(vn), v);
    }
  } else if (Is(key, kn, "gateway_key")) {
    PublicKey k{};
    if (!ParseHexBytes(v, vn, k.data(), k.size())) {
      return Reply(ConsoleAction::kNone, "error set gateway_key: want 64 hex digits, got %u characters", unsigned(vn));
    }
    b.gateway_public_key = k;
  } else if (Is(key, kn, "wifi_ssid")) {
    if (vn > kMaxWifiSsidBytes) {
      return Reply(ConsoleAction::kNone, "error set wifi_ssid: %u bytes, at most %u", unsigned(vn), unsigned(kMaxWifiSsidBytes));
    }
    rec->wifi_ssid.fill('\0');
    std::memcpy(rec->wifi_ssid.data(), v, vn);
  } else if (clearable) {
    if (vn > kMaxWifiPasswordBytes) {
      return Reply(ConsoleAction::kNone, "error set wifi_password: %u bytes, at most %u", unsigned(vn), unsigned(kMaxWifiPasswordBytes));
    }
    rec->wifi_password.fill('\0');
    if (has_value) std::memcpy(rec->wifi_password.data(), v, vn);
  } else {
    return Reply(ConsoleAction::kNone, "error set: unknown field \"%.*s\"", int(kn), key);
  }
  return Reply(ConsoleAction::kNone, "ok");
}

}  // namespace

Result<size_t> EncodeProvisioningRecord(const ProvisioningRecord& record, std::span<uint8_t> out) {
  if (out.size() < kProvisioningRecordBytes) {
    return Status(StatusCode::kResourceExhausted, "provisioning record: output buffer too small");
  }
  uint8_t* p = out.data();
  std::memset(p, 0, kProvisioningRecordBytes);
  const BoardProvisioning& b = record.board;
  p[0] = kRecordVersion;
  p[1] = static_cast<uint8_t>((b.is_anchor ? kFlagAnchor : 0) | (b.has_gateway ? kFlagGateway : 0));
  Put16(p + 2, b.short_address);
  Put16(p + 4, b.pan);
  Put16(p + 6, b.tx_antenna_delay_ticks);
  Put16(p + 8, b.rx_antenna_delay_ticks);
  std::memcpy(p + 10, b.gateway.ipv4, 4);
  Put16(p + 14, b.gateway.port);
  for (int i = 0; i < 8; ++i) p[16 + i] = static_cast<uint8_t>(b.device_id >> (8 * i));
  std::memcpy(p + 24, b.gateway_public_key.data(), kPublicKeyBytes);
  PutString(p + 56, record.wifi_ssid.data(), kMaxWifiSsidBytes);
  PutString(p + 89, record.wifi_password.data(), kMaxWifiPasswordBytes);
  return kProvisioningRecordBytes;
}

Status DecodeProvisioningRecord(std::span<const uint8_t> in, ProvisioningRecord* out) {
  if (in.size() != kProvisioningRecordBytes) {
    return Status(StatusCode::kDataLoss, "provisioning record: wrong size");
  }
  const uint8_t* p = in.data();
  if (p[0] != kRecordVersion) return Status(StatusCode::kDataLoss, "provisioning record: unknown version");
  ProvisioningRecord r;
  BoardProvisioning& b = r.board;
  b.is_anchor = (p[1] & kFlagAnchor) != 0;
  b.has_gateway = (p[1] & kFlagGateway) != 0;
  b.short_address = Get16(p + 2);
  b.pan = Get16(p + 4);
  b.tx_antenna_delay_ticks = Get16(p + 6);
  b.rx_antenna_delay_ticks = Get16(p + 8);
  std::memcpy(b.gateway.ipv4, p + 10, 4);
  b.gateway.port = Get16(p + 14);
  b.device_id = 0;
  for (int i = 7; i >= 0; --i) b.device_id = b.device_id << 8 | p[16 + i];
  std::memcpy(b.gateway_public_key.data(), p + 24, kPublicKeyBytes);
  if (!GetString(p + 56, kMaxWifiSsidBytes, r.wifi_ssid.data()) ||
      !GetString(p + 89, kMaxWifiPasswordBytes, r.wifi_password.data())) {
    return Status(StatusCode::kDataLoss, "provisioning record: bad Wi-Fi string length");
  }
  if (b.has_gateway && b.gateway.port == 0) {
    return Status(StatusCode::kDataLoss, "provisioning record: gateway with port 0");
  }
  *out = r;
  return Status::Ok();
}

ConsoleReply HandleProvisioningLine(const char* line, size_t len, ProvisioningRecord* record) {
  if (len > kMaxConsoleLineBytes) {
    return Reply(ConsoleAction::kNone, "error command: line of %u bytes, at most %u", unsigned(len),
                 unsigned(kMaxConsoleLineBytes));
  }
  Tokens t{line, len};
  const char* cmd = nullptr;
  size_t n = 0;
  if (!t.Next(&cmd, &n)) return Reply(ConsoleAction::kNone, "error command: empty line");
  if (Is(cmd, n, "set")) return Set(t, record);
  if (!t.AtEnd()) return Reply(ConsoleAction::kNone, "error %.*s: takes no arguments", int(n), cmd);
  if (Is(cmd, n, "show")) return Show(*record);
  if (Is(cmd, n, "save")) return Reply(ConsoleAction::kSave, "ok saved");
  if (Is(cmd, n, "reboot")) return Reply(ConsoleAction::kReboot, "ok rebooting");
  return Reply(ConsoleAction::kNone, "error command: unknown \"%.*s\" (show, set, save, reboot)", int(n), cmd);
}

}  // namespace uwb
