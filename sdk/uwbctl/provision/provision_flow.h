// The provisioning conversation `uwbctl provision` has with a board's console
// (firmware/app/provisioning.h, docs/protocol.md "Provisioning console"), every line framed with
// its CRC and every reply's CRC checked: check the board answers ("show"), drop any unsaved edits
// ("discard"), send one "set" per given field (release keys: "clear release_keys" then one
// "set release_key N" each), "save", read the record back ("show": the board's device id and
// identity key fingerprint), and "reboot" unless told not to.
//
// Stops at the first refused command and names it with the board's reason; nothing is saved then
// (the board drops its staged edits at a refusal and keeps its stored record).
// Not thread-safe.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "sdk/uwbctl/provision/serial_console.h"

namespace uwb {

struct ProvisionRequest {
  std::optional<std::string> role;            // "anchor" | "tag"
  std::optional<std::string> device_id;       // 16 hex digits
  std::optional<uint32_t> short_address;      // 0..65535
  std::optional<uint32_t> pan;                // 0..65535
  std::optional<std::pair<uint32_t, uint32_t>> antenna_delay;  // tx, rx ticks
  std::optional<std::string> gateway;         // "A.B.C.D:PORT" or "none"
  std::optional<std::string> gateway_key_hex; // 64 hex digits (uwbd's gateway.pub)
  std::optional<std::string> wifi_ssid;
  std::optional<std::string> wifi_password;   // empty: clear
  std::optional<uint32_t> hardware_revision;  // 1..65535
  std::vector<std::string> release_keys_hex;  // 0..2 Ed25519 public keys, 64 hex digits each;
                                              // non-empty replaces the board's release keys
  bool reboot = true;
  std::chrono::milliseconds timeout{3000};     // per command
};

struct ProvisionOutcome {
  std::string before;              // the board's "show" reply before any change
  std::string after;               // and after "save"
  std::vector<std::string> sent;   // the commands, in order (wifi password masked)
  std::string device_id;           // from `after`: 16 hex digits
  std::string board_key;           // from `after`: the identity key's fingerprint, or "none"
};

// The value of `key=` in a "show" reply, or "" if absent: the first occurrence, or with `last` the
// last one (for fields after the Wi-Fi SSID, which is free text).
std::string ShowField(const std::string& show, const std::string& key, bool last = false);

// The set commands the request makes, in the order they are sent.
std::vector<std::string> ProvisionCommands(const ProvisionRequest& request);

Result<ProvisionOutcome> RunProvisioning(SerialConsole& console, const ProvisionRequest& request);

// Reads a gateway.pub (64 hex digits, whitespace around allowed); kInvalidArgument naming the file.
Result<std::string> ReadGatewayKeyFile(const std::string& path);
// Reads a release key's KEY.pub (`uwbctl firmware keygen`: the Ed25519 public key as 64 hex digits
// and a newline); kInvalidArgument naming the file. Lower-case hex.
Result<std::string> ReadReleaseKeyFile(const std::string& path);

}  // namespace uwb
