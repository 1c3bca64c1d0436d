// Provisioning of a board over its serial console: the record a platform keeps (the board's
// BoardProvisioning plus its Wi-Fi credentials) and the framed line protocol that edits it
// (docs/protocol.md "Provisioning console" is the reference; this is the summary).
//
// Record (version 2, fixed 224 bytes, little-endian), kept by the platform outside the Board's
// hal::Storage region (ESP32: its own NVS key; the platform's store checks integrity):
//   0 u8 version (2) | 1 u8 flags (bit 0 anchor, bit 1 has gateway) | 2 u16 short address
//   4 u16 pan | 6 u16 tx antenna delay | 8 u16 rx antenna delay | 10 ipv4[4] | 14 u16 port
//   16 u64 device id | 24 32 gateway X25519 public key | 56 u8 ssid length | 57 32 ssid
//   89 u8 password length | 90 64 password | 154 u16 hardware revision | 156 u8 release key count
//   (0..2) | 157 u8 reserved (0) | 158 32 release key 0 (Ed25519) | 190 32 release key 1
//   222 u16 reserved (0)
// Version 1 (156 bytes: the same fields up to 154, then u16 reserved) still decodes: hardware
// revision 1, no release keys.
//
// Console: one command per line, ASCII, fields separated by single spaces. A line may end with a
// frame check " *XXXX": CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0) of
// the bytes before " *", as 4 hex digits. A line with a wrong check is answered "error crc: ..."
// and changes nothing; a framed line's reply carries the same suffix over the reply's bytes. Lines
// without a check are accepted (a person at a terminal) and answered without one; tools always
// frame (uwbctl provision does). Every reply is one line, "ok ..." or "error <what>: <why>".
//   show                          the staged record (see docs/protocol.md for the fields)
//   set role anchor|tag
//   set device_id <16 hex digits>
//   set short <0..65535>          0: wait for the gateway's Welcome
//   set pan <0..65535>
//   set antenna_delay <tx> <rx>   device ticks
//   set gateway A.B.C.D:PORT      also sets has_gateway; "set gateway none" clears it
//   set gateway_key <64 hex>      the gateway's X25519 public key (uwbd's gateway.pub)
//   set hardware_revision <1..65535>
//   set release_key <0|1> <64 hex> a release Ed25519 public key (a valid, not small-order point);
//                                 index 1 needs index 0 set
//   clear release_keys
//   set wifi_ssid <ssid>          1..32 bytes, no spaces
//   set wifi_password <password>  0..64 bytes, no spaces ("set wifi_password" alone clears it)
//   discard                       drops the staged changes (back to the stored record)
//   save                          the platform persists the staged record ("ok saved")
//   reboot                        the platform restarts (after "ok rebooting")
// Staging: commands edit `staged`; `stored` is what the platform last loaded or persisted. A
// refused command (any "error" reply, including "error crc") changes nothing and also discards
// every unsaved change (staged = stored), so a later "save" can never persist a half-applied set.
// Platform lines (e.g. the ESP32's "info") may be handled before the line reaches the console; use
// ParseConsoleFrame / SealConsoleReply for them.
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

inline constexpr size_t kProvisioningRecordBytes = 224;    // version 2 (written)
inline constexpr size_t kProvisioningRecordV1Bytes = 156;  // version 1 (still read)
inline constexpr size_t kMaxWifiSsidBytes = 32;
inline constexpr size_t kMaxWifiPasswordBytes = 64;
inline constexpr size_t kMaxConsoleLineBytes = 160;  // longest line (frame check included), no newline
inline constexpr size_t kConsoleReplyBytes = 384;    // longest reply (show: ~330) + frame check + NUL
inline constexpr size_t kConsoleFrameBytes = 6;      // " *XXXX"

struct ProvisioningRecord {
  BoardProvisioning board;
  std::array<char, kMaxWifiSsidBytes + 1> wifi_ssid{};          // NUL-terminated
  std::array<char, kMaxWifiPasswordBytes + 1> wifi_password{};  // NUL-terminated
};

// Writes kProvisioningRecordBytes (version 2); kResourceExhausted if `out` is shorter,
// kInvalidArgument for more than kMaxReleaseKeys release keys.
Result<size_t> EncodeProvisioningRecord(const ProvisioningRecord& record, std::span<uint8_t> out);
// Version 2 (kProvisioningRecordBytes) or version 1 (kProvisioningRecordV1Bytes, migrated: hardware
// revision 1, no release keys). kDataLoss naming the field for a wrong size, version or field.
Status DecodeProvisioningRecord(std::span<const uint8_t> in, ProvisioningRecord* out);

// The frame check: core/common/crc16.h (CRC-16/CCITT-FALSE) over the line's bytes.
uint16_t ConsoleCrc16(const char* bytes, size_t len);

// One received line split into its command and its optional frame check.
struct ConsoleFrame {
  const char* body = nullptr;  // the command (points into the line)
  size_t body_len = 0;
  bool framed = false;  // the line ended with " *XXXX"
  bool crc_ok = true;   // false: framed and the check does not match (or is not 4 hex digits)
  uint16_t received = 0, computed = 0;
};
ConsoleFrame ParseConsoleFrame(const char* line, size_t len);

enum class ConsoleAction : uint8_t {
  kNone,    // the reply says what happened (the staged record may have changed)
  kSave,    // persist `staged`, then CommitSaved(), then reply
  kReboot,  // reply, then restart
};

struct ConsoleReply {
  ConsoleAction action = ConsoleAction::kNone;
  std::array<char, kConsoleReplyBytes> text{};  // NUL-terminated, no newline
};

// Appends " *XXXX" (the CRC of the text so far) when `framed`; the text is cut to leave room.
void SealConsoleReply(ConsoleReply* reply, bool framed);

// The console's state: owned by the platform, edited by HandleProvisioningLine.
struct ProvisioningConsole {
  ProvisioningRecord stored;  // what the platform last loaded or persisted
  ProvisioningRecord staged;  // stored + the accepted changes since; what "save" persists
  // The board's identity public key (never its secret) for show's board_key=, set by the platform
  // once the firmware has it; null: "none".
  const PublicKey* board_key = nullptr;
};

// Applies a BLE provisioning commit (ble_config_codec.h) to `record`: the gateway (address and
// pinned key, has_gateway set), the Wi-Fi credentials, the release keys, whichever it carries.
// kInvalidArgument (and `record` unchanged) for a value the console would refuse too.
Status ApplyBleProvisioningEdit(const BleProvisioningEdit& edit, ProvisioningRecord* record);
// The record's Wi-Fi as the BLE characteristic reads it (ssid, password_set).
BleWifi BleWifiOf(const ProvisioningRecord& record);

// A console starting from `record` (stored = staged = record).
ProvisioningConsole MakeProvisioningConsole(const ProvisioningRecord& record);
// The platform persisted `staged`: it becomes `stored`.
void CommitSaved(ProvisioningConsole* console);

// Executes one line (without the line terminator; with or without a frame check). The reply is
// sealed already when the line was framed.
ConsoleReply HandleProvisioningLine(const char* line, size_t len, ProvisioningConsole* console);

}  // namespace uwb
