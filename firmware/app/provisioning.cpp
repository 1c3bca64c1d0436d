#include "firmware/app/provisioning.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>

#include <sodium.h>

#include "core/common/crc16.h"
#include "core/ota/firmware_image.h"

namespace uwb {
namespace {

constexpr uint8_t kRecordVersion = 2;
constexpr uint8_t kRecordVersion1 = 1;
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
    if (d > max || v > (max - d) / 10) return false;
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

void Hex(const uint8_t* bytes, size_t n, char* out) {
  static const char kDigits[] = "0123456789abcdef";
  for (size_t i = 0; i < n; ++i) {
    out[2 * i] = kDigits[bytes[i] >> 4];
    out[2 * i + 1] = kDigits[bytes[i] & 15];
  }
  out[2 * n] = '\0';
}

bool RecordsEqual(const ProvisioningRecord& a, const ProvisioningRecord& b) {
  std::array<uint8_t, kProvisioningRecordBytes> x{}, y{};
  const Result<size_t> nx = EncodeProvisioningRecord(a, x), ny = EncodeProvisioningRecord(b, y);
  return nx.ok() && ny.ok() && x == y;
}

ConsoleReply Show(const ProvisioningConsole& console) {
  const ProvisioningRecord& rec = console.staged;
  const BoardProvisioning& b = rec.board;
  char gw[24] = "none";
  if (b.has_gateway) {
    std::snprintf(gw, sizeof gw, "%u.%u.%u.%u:%u", b.gateway.ipv4[0], b.gateway.ipv4[1],
                  b.gateway.ipv4[2], b.gateway.ipv4[3], b.gateway.port);
  }
  bool key_set = false;
  for (uint8_t byte : b.gateway_public_key) key_set = key_set || byte != 0;
  const KeyFingerprint fp = FingerprintOf(b.gateway_public_key);
  // Release keys by key id (ota::ReleaseKeyId, 16 hex digits), comma-separated.
  char release[2 * (2 * ota::kKeyIdBytes + 1)] = "none";
  for (size_t i = 0; i < b.release_key_count && i < kMaxReleaseKeys; ++i) {
    const ota::KeyId id = ota::ReleaseKeyId(b.release_keys[i]);
    char* at = release + i * (2 * ota::kKeyIdBytes + 1);
    if (i > 0) at[-1] = ',';
    Hex(id.data(), id.size(), at);
  }
  const KeyFingerprint board_fp =
      console.board_key != nullptr ? FingerprintOf(*console.board_key) : KeyFingerprint{};
  return Reply(ConsoleAction::kNone,
               "ok device_id=%016llx role=%s short=%u pan=0x%04X antenna_delay=%u/%u gateway=%s "
               "gateway_key=%s wifi_ssid=%s wifi_password=%s hardware_revision=%u release_keys=%s "
               "board_key=%s unsaved=%s",
               static_cast<unsigned long long>(b.device_id), b.is_anchor ? "anchor" : "tag",
               b.short_address, b.pan, b.tx_antenna_delay_ticks, b.rx_antenna_delay_ticks, gw,
               key_set ? fp.data() : "unset", rec.wifi_ssid[0] != '\0' ? rec.wifi_ssid.data() : "unset",
               rec.wifi_password[0] != '\0' ? "set" : "unset", b.hardware_revision, release,
               console.board_key != nullptr ? board_fp.data() : "none",
               RecordsEqual(console.stored, console.staged) ? "no" : "yes");
}

// An Ed25519 public key a signature can be checked against: a canonical point of the main
// subgroup, not of small order (libsodium's own checks for a verifying key).
bool ValidEd25519PublicKey(const ota::ReleasePublicKey& key) {
  return crypto_core_ed25519_is_valid_point(key.data()) == 1;
}

ConsoleReply SetReleaseKey(Tokens& t, BoardProvisioning* b) {
  const char* idx = nullptr;
  size_t in = 0;
  const char* v = nullptr;
  size_t vn = 0;
  if (!t.Next(&idx, &in) || !t.Next(&v, &vn) || !t.AtEnd()) {
    return Reply(ConsoleAction::kNone, "error set release_key: want <index 0|1> <64 hex digits>");
  }
  uint64_t index = 0;
  if (!ParseUnsigned(idx, in, kMaxReleaseKeys - 1, &index)) {
    return Reply(ConsoleAction::kNone, "error set release_key: index \"%.*s\" is not 0..%u", int(in), idx,
                 unsigned(kMaxReleaseKeys - 1));
  }
  if (index > b->release_key_count) {
    return Reply(ConsoleAction::kNone, "error set release_key %u: set release_key %u first", unsigned(index),
                 unsigned(b->release_key_count));
  }
  ota::ReleasePublicKey k{};
  if (!ParseHexBytes(v, vn, k.data(), k.size())) {
    return Reply(ConsoleAction::kNone, "error set release_key %u: want 64 hex digits (an Ed25519 public key), got %u characters",
                 unsigned(index), unsigned(vn));
  }
  if (!ValidEd25519PublicKey(k)) {
    return Reply(ConsoleAction::kNone,
                 "error set release_key %u: not a valid Ed25519 public key (not on the curve, or of small order)",
                 unsigned(index));
  }
  for (size_t i = 0; i < b->release_key_count; ++i) {
    if (i != index && b->release_keys[i] == k) {
      return Reply(ConsoleAction::kNone, "error set release_key %u: the same key as release_key %u",
                   unsigned(index), unsigned(i));
    }
  }
  b->release_keys[index] = k;
  if (index == b->release_key_count) ++b->release_key_count;
  return Reply(ConsoleAction::kNone, "ok");
}

ConsoleReply Set(Tokens& t, ProvisioningRecord* rec) {
  const char* key = nullptr;
  size_t kn = 0;
  if (!t.Next(&key, &kn)) return Reply(ConsoleAction::kNone, "error set: missing field name");
  if (Is(key, kn, "release_key")) return SetReleaseKey(t, &rec->board);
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
  } else if (Is(key, kn, "hardware_revision")) {
    if (!ParseUnsigned(v, vn, 65535, &n) || n == 0) {
      return Reply(ConsoleAction::kNone, "error set hardware_revision: \"%.*s\" is not 1..65535", int(vn), v);
    }
    b.hardware_revision = static_cast<uint16_t>(n);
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
    bool zero = true;
    for (uint8_t byte : k) zero = zero && byte == 0;
    if (zero) return Reply(ConsoleAction::kNone, "error set gateway_key: the all-zero key is not a public key");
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

ConsoleReply Dispatch(const char* line, size_t len, ProvisioningConsole* console) {
  Tokens t{line, len};
  const char* cmd = nullptr;
  size_t n = 0;
  if (!t.Next(&cmd, &n)) return Reply(ConsoleAction::kNone, "error command: empty line");
  if (Is(cmd, n, "set")) {
    ProvisioningRecord edit = console->staged;  // applied only when the whole command is accepted
    ConsoleReply r = Set(t, &edit);
    if (r.text[0] == 'o') console->staged = edit;
    return r;
  }
  if (Is(cmd, n, "clear")) {
    const char* what = nullptr;
    size_t wn = 0;
    if (!t.Next(&what, &wn) || !Is(what, wn, "release_keys") || !t.AtEnd()) {
      return Reply(ConsoleAction::kNone, "error clear: only \"clear release_keys\"");
    }
    console->staged.board.release_keys = {};
    console->staged.board.release_key_count = 0;
    return Reply(ConsoleAction::kNone, "ok");
  }
  if (!t.AtEnd()) return Reply(ConsoleAction::kNone, "error %.*s: takes no arguments", int(n), cmd);
  if (Is(cmd, n, "show")) return Show(*console);
  if (Is(cmd, n, "discard")) {
    console->staged = console->stored;
    return Reply(ConsoleAction::kNone, "ok discarded");
  }
  if (Is(cmd, n, "save")) return Reply(ConsoleAction::kSave, "ok saved");
  if (Is(cmd, n, "reboot")) return Reply(ConsoleAction::kReboot, "ok rebooting");
  return Reply(ConsoleAction::kNone,
               "error command: unknown \"%.*s\" (show, set, clear, discard, save, reboot)", int(n), cmd);
}

}  // namespace

Result<size_t> EncodeProvisioningRecord(const ProvisioningRecord& record, std::span<uint8_t> out) {
  if (out.size() < kProvisioningRecordBytes) {
    return Status(StatusCode::kResourceExhausted, "provisioning record: output buffer too small");
  }
  const BoardProvisioning& b = record.board;
  if (b.release_key_count > kMaxReleaseKeys) {
    return Status(StatusCode::kInvalidArgument, "provisioning record: more than 2 release keys");
  }
  uint8_t* p = out.data();
  std::memset(p, 0, kProvisioningRecordBytes);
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
  Put16(p + 154, b.hardware_revision);
  p[156] = b.release_key_count;
  for (size_t i = 0; i < b.release_key_count; ++i) {
    std::memcpy(p + 158 + 32 * i, b.release_keys[i].data(), ota::kReleasePublicKeyBytes);
  }
  return kProvisioningRecordBytes;
}

Status DecodeProvisioningRecord(std::span<const uint8_t> in, ProvisioningRecord* out) {
  if (in.empty()) return Status(StatusCode::kDataLoss, "provisioning record: empty");
  const uint8_t* p = in.data();
  const bool v2 = p[0] == kRecordVersion;
  if (!v2 && p[0] != kRecordVersion1) return Status(StatusCode::kDataLoss, "provisioning record: unknown version");
  if (in.size() != (v2 ? kProvisioningRecordBytes : kProvisioningRecordV1Bytes)) {
    return Status(StatusCode::kDataLoss, "provisioning record: wrong size for its version");
  }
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
  if (v2) {
    b.hardware_revision = Get16(p + 154);
    if (b.hardware_revision == 0) return Status(StatusCode::kDataLoss, "provisioning record: hardware revision 0");
    if (p[156] > kMaxReleaseKeys) {
      return Status(StatusCode::kDataLoss, "provisioning record: release key count above 2");
    }
    b.release_key_count = p[156];
    for (size_t i = 0; i < b.release_key_count; ++i) {
      std::memcpy(b.release_keys[i].data(), p + 158 + 32 * i, ota::kReleasePublicKeyBytes);
    }
  } else {  // version 1: no hardware revision or release keys were provisioned
    b.hardware_revision = 1;
    b.release_key_count = 0;
  }
  *out = r;
  return Status::Ok();
}

uint16_t ConsoleCrc16(const char* bytes, size_t len) {
  return Crc16CcittFalse(reinterpret_cast<const uint8_t*>(bytes), len);
}

ConsoleFrame ParseConsoleFrame(const char* line, size_t len) {
  ConsoleFrame f;
  f.body = line;
  f.body_len = len;
  if (len < kConsoleFrameBytes || line[len - 6] != ' ' || line[len - 5] != '*') return f;
  f.framed = true;
  f.body_len = len - kConsoleFrameBytes;
  f.computed = ConsoleCrc16(line, f.body_len);
  uint16_t v = 0;
  for (size_t i = len - 4; i < len; ++i) {
    const int d = HexDigit(line[i]);
    if (d < 0) {
      f.crc_ok = false;
      return f;
    }
    v = static_cast<uint16_t>(v << 4 | d);
  }
  f.received = v;
  f.crc_ok = v == f.computed;
  return f;
}

void SealConsoleReply(ConsoleReply* reply, bool framed) {
  if (!framed) return;
  char* text = reply->text.data();
  size_t n = strnlen(text, reply->text.size());
  if (n > reply->text.size() - 1 - kConsoleFrameBytes) n = reply->text.size() - 1 - kConsoleFrameBytes;
  std::snprintf(text + n, kConsoleFrameBytes + 1, " *%04X", ConsoleCrc16(text, n));
}

Status ApplyBleProvisioningEdit(const BleProvisioningEdit& edit, ProvisioningRecord* record) {
  ProvisioningRecord r = *record;
  if (edit.has_gateway) {
    if (edit.gateway.endpoint.port == 0) return Status(StatusCode::kInvalidArgument, "gateway: port 0");
    r.board.gateway = edit.gateway.endpoint;
    r.board.gateway_public_key = edit.gateway.public_key;
    r.board.has_gateway = true;
  }
  if (edit.has_wifi) {
    if (edit.wifi.ssid_len == 0 || edit.wifi.ssid_len > kMaxWifiSsidBytes ||
        edit.wifi.password_len > kMaxWifiPasswordBytes) {
      return Status(StatusCode::kInvalidArgument, "wifi: ssid 1..32 bytes, password 0..64 bytes");
    }
    r.wifi_ssid.fill('\0');
    r.wifi_password.fill('\0');
    std::memcpy(r.wifi_ssid.data(), edit.wifi.ssid.data(), edit.wifi.ssid_len);
    std::memcpy(r.wifi_password.data(), edit.wifi.password.data(), edit.wifi.password_len);
  }
  if (edit.has_release_keys) {
    if (edit.release_keys.count > kMaxReleaseKeys) {
      return Status(StatusCode::kInvalidArgument, "release keys: more than 2");
    }
    r.board.release_keys = {};
    for (size_t i = 0; i < edit.release_keys.count; ++i) {
      std::memcpy(r.board.release_keys[i].data(), edit.release_keys.keys[i].data(), ota::kReleasePublicKeyBytes);
      if (!ValidEd25519PublicKey(r.board.release_keys[i])) {
        return Status(StatusCode::kInvalidArgument, "release keys: not a valid Ed25519 public key");
      }
    }
    r.board.release_key_count = edit.release_keys.count;
  }
  *record = r;
  return Status::Ok();
}

BleWifi BleWifiOf(const ProvisioningRecord& record) {
  BleWifi w;
  w.ssid_len = static_cast<uint8_t>(strnlen(record.wifi_ssid.data(), kMaxWifiSsidBytes));
  std::memcpy(w.ssid.data(), record.wifi_ssid.data(), w.ssid_len);
  w.password_set = record.wifi_password[0] != '\0';
  return w;
}

ProvisioningConsole MakeProvisioningConsole(const ProvisioningRecord& record) {
  ProvisioningConsole c;
  c.stored = record;
  c.staged = record;
  return c;
}

void CommitSaved(ProvisioningConsole* console) { console->stored = console->staged; }

ConsoleReply HandleProvisioningLine(const char* line, size_t len, ProvisioningConsole* console) {
  ConsoleReply r;
  bool framed = false;
  if (len > kMaxConsoleLineBytes) {
    r = Reply(ConsoleAction::kNone, "error command: line of %u bytes, at most %u", unsigned(len),
              unsigned(kMaxConsoleLineBytes));
  } else {
    const ConsoleFrame f = ParseConsoleFrame(line, len);
    framed = f.framed;
    if (!f.crc_ok) {
      r = Reply(ConsoleAction::kNone, "error crc: the line's check %.4s is not %04X (CRC-16/CCITT-FALSE of the bytes before \" *\"); nothing changed",
                line + len - 4, f.computed);
    } else {
      r = Dispatch(f.body, f.body_len, console);
    }
  }
  if (r.text[0] == 'e' && !RecordsEqual(console->staged, console->stored)) {
    // Refused: nothing of this command applied, and the unsaved changes are dropped too.
    console->staged = console->stored;
    const size_t n = strnlen(r.text.data(), r.text.size());
    std::snprintf(r.text.data() + n, r.text.size() - n, "; unsaved changes discarded");
  }
  SealConsoleReply(&r, framed);
  return r;
}

}  // namespace uwb
