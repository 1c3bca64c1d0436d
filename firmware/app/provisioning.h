// Provisioning of a board over its serial console: the record a platform keeps (the board's
// BoardProvisioning plus its Wi-Fi credentials) and the line protocol that edits it.
//
// Record (version 1, fixed 156 bytes, little-endian), kept by the platform outside the Board's
// hal::Storage region (ESP32: its own NVS key; the platform's store checks integrity):
//   0 u8 version | 1 u8 flags (bit 0 anchor, bit 1 has gateway) | 2 u16 short address | 4 u16 pan
//   6 u16 tx antenna delay | 8 u16 rx antenna delay | 10 ipv4[4] | 14 u16 port | 16 u64 device id
//   24 32 gateway X25519 public key | 56 u8 ssid length | 57 32 ssid | 89 u8 password length
//   90 64 password | 154 u16 reserved (0)
//
// Console protocol (one command per line, ASCII, fields separated by single spaces; every reply is
// one line starting "ok" or "error <what>: <why>"). Used by a person on a terminal and by tools:
//   show                          the record: "ok device_id=... role=... short=... pan=...
//                                 antenna_delay=TX/RX gateway=A.B.C.D:PORT|none gateway_key=<fp>
//                                 wifi_ssid=... wifi_password=set|unset"
//   set role anchor|tag
//   set device_id <16 hex digits>
//   set short <0..65535>          0: wait for the gateway's Welcome
//   set pan <0..65535>
//   set antenna_delay <tx> <rx>   device ticks
//   set gateway A.B.C.D:PORT      also sets has_gateway; "set gateway none" clears it
//   set gateway_key <64 hex>      the gateway's public key (uwbd's gateway.pub)
//   set wifi_ssid <ssid>          1..32 bytes, no spaces
//   set wifi_password <password>  0..64 bytes, no spaces ("set wifi_password" alone clears it)
//   save                          the platform persists the record ("ok saved")
//   reboot                        the platform restarts (after "ok rebooting")
// Anything else is answered "error command: ..." and changes nothing. Platform lines (e.g. "info")
// may be handled before the line reaches the console.
//
// Pure functions and a fixed-size parser; no heap. Threading: one context (the console's).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "firmware/app/board.h"

namespace uwb {

inline constexpr size_t kProvisioningRecordBytes = 156;
inline constexpr size_t kMaxWifiSsidBytes = 32;
inline constexpr size_t kMaxWifiPasswordBytes = 64;
inline constexpr size_t kMaxConsoleLineBytes = 160;  // longest command line without the newline
inline constexpr size_t kConsoleReplyBytes = 320;    // longest reply + NUL

struct ProvisioningRecord {
  BoardProvisioning board;
  std::array<char, kMaxWifiSsidBytes + 1> wifi_ssid{};          // NUL-terminated
  std::array<char, kMaxWifiPasswordBytes + 1> wifi_password{};  // NUL-terminated
};

// Writes kProvisioningRecordBytes; kResourceExhausted if `out` is shorter.
Result<size_t> EncodeProvisioningRecord(const ProvisioningRecord& record, std::span<uint8_t> out);
// kDataLoss for a wrong size, version or field length.
Status DecodeProvisioningRecord(std::span<const uint8_t> in, ProvisioningRecord* out);

enum class ConsoleAction : uint8_t {
  kNone,    // the reply says what happened (the record may have changed in RAM)
  kSave,    // persist the record, then reply
  kReboot,  // reply, then restart
};

struct ConsoleReply {
  ConsoleAction action = ConsoleAction::kNone;
  std::array<char, kConsoleReplyBytes> text{};  // NUL-terminated, no newline
};

// Executes one command line (without the line terminator) against `record`.
ConsoleReply HandleProvisioningLine(const char* line, size_t len, ProvisioningRecord* record);

}  // namespace uwb
