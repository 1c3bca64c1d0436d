// The provisioning conversation `uwbctl provision` has with a board's console
// (firmware/app/provisioning.h): check the board answers ("show"), send one "set" per given field,
// "save", read the record back ("show"), and "reboot" unless told not to.
//
// Stops at the first refused command and names it with the board's reason; nothing is saved then
// (the board keeps its stored record; the RAM copy it edited is dropped at its next reboot).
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
  bool reboot = true;
  std::chrono::milliseconds timeout{3000};     // per command
};

struct ProvisionOutcome {
  std::string before;              // the board's "show" reply before any change
  std::string after;               // and after "save"
  std::vector<std::string> sent;   // the commands, in order (wifi password masked)
};

// The set commands the request makes, in the order they are sent.
std::vector<std::string> ProvisionCommands(const ProvisionRequest& request);

Result<ProvisionOutcome> RunProvisioning(SerialConsole& console, const ProvisionRequest& request);

// Reads a gateway.pub (64 hex digits, whitespace around allowed); kInvalidArgument naming the file.
Result<std::string> ReadGatewayKeyFile(const std::string& path);

}  // namespace uwb
