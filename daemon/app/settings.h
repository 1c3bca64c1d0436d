// Settings of uwbd: every one has an embedded default, may be set in a TOML file (`--config FILE`,
// flat `key = value` pairs, keys as below) and by a command-line flag (`--key-with-dashes`).
// Precedence: default < file < flag. `uwbd` with no arguments runs a working site in ./uwbd-state.
//
// Reload (SIGHUP): the file is read again and the same flags re-applied; settings marked live take
// effect at once, the others are logged as needing a restart and keep their old value.
//
// Adding a setting: a field in Settings plus one row in the table in settings.cpp (key, help, live,
// parser); the flag, the TOML key, --help, --print-config and reload diffing follow from it.
// Thread-safety: plain values; the functions are reentrant.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"

namespace uwb {

enum class EnrollMode : uint8_t { kManual, kAuto };

struct Settings {
  std::string state_dir = "./uwbd-state";  // database, keys; created 0700 if absent  [restart]
  std::string bind = "127.0.0.1";          // IPv4/IPv6 literal for every listener     [restart]
  std::string api_bind;                    // for the HTTP and gRPC ports only; "" = bind [restart]
  uint16_t udp_port = 7710;                // device protocol; 0 = any free port        [restart]
  uint16_t http_port = 8080;               // HTTP: /healthz, /metrics, REST, WebSocket [restart]
  uint16_t grpc_port = 50051;              // gRPC API                                  [restart]
  EnrollMode enroll = EnrollMode::kManual; // unknown boards: wait for approval / approve [live]
  uint32_t enroll_auto_per_minute = 10;    // enroll=auto approves at most this many a minute [restart]
  uint32_t enroll_auto_max_total = 100;    // ... and at most this many per uwbd run        [restart]
  std::string survey;                      // CSV loaded at start; "" = none            [restart]
  std::string log_level = "info";          // trace|debug|info|warn|error|critical|off  [live]
  uint32_t position_history_retention_days = 30;  // days of position history kept     [live]
  uint32_t position_batch_ms = 250;        // position history write batch, ms          [live]
  uint32_t position_downsample_ms = 1000;  // history older than the next one: one sample per tag,
                                           // source and this many ms; 0 = keep every sample  [live]
  uint32_t position_downsample_after_hours = 24;  // age at which history is downsampled, hours [live]
  std::string web_root;                    // static files for the web UI; "" = none    [restart]
  std::string api_tls_cert;                // PEM certificate chain for gRPC TLS; "" = plaintext [restart]
  std::string api_tls_key;                 // PEM private key of api_tls_cert           [restart]
  std::string http_tls_cert;               // PEM certificate chain: HTTP port is HTTPS only; "" = HTTP [restart]
  std::string http_tls_key;                // PEM private key of http_tls_cert          [restart]
  uint32_t http_max_connections = 512;     // open HTTP connections in total            [restart]
  uint32_t http_max_connections_per_source = 32;  // ... per client IP address          [restart]
  uint32_t http_header_timeout_ms = 10000; // a request's header must arrive within, ms [restart]
  // This gateway's site name, in MQTT topics and payloads (one MQTT topic level)   [restart]
  std::string site_id = "site";
  // MQTT publisher (daemon/mqtt, docs/mqtt.md). Off while mqtt_url is empty.        [restart, all]
  std::string mqtt_url;                    // mqtt://host[:1883] or mqtts://host[:8883]
  std::string mqtt_ca_file;                // PEM CA bundle for mqtts://; "" = system default
  std::string mqtt_cert_file;              // PEM client certificate (optional, mqtts://)
  std::string mqtt_key_file;               // PEM private key of mqtt_cert_file
  std::string mqtt_username;               // "" = no login
  std::string mqtt_password_file;          // file whose first line is the password
  std::string mqtt_client_id;              // "" = "uwbd-<site_id>"
  uint32_t mqtt_qos = 0;                   // 0, 1 or 2
  std::string mqtt_topic_prefix;           // "" = "uwb/<site_id>"
  std::string mqtt_topic_layout = "native";// "native" or "pans"
  uint32_t mqtt_tag_rate_limit_hz = 0;     // max position messages per tag per second; 0 = no limit
  uint32_t mqtt_ranges = 0;                // 1: also publish <prefix>/tags/<id>/ranges
  uint32_t mqtt_queue = 4096;              // hub -> MQTT queue, updates; older ones dropped and counted
  uint32_t mqtt_thread_nice = 10;          // MQTT thread: uwbd's nice + this, 0..19: ingest wins the CPU
  // Push to an external omlox hub (daemon/omlox, docs/omlox.md). Off while omlox_hub_url is empty. [restart, all]
  std::string omlox_hub_url;               // http(s)://host[:port][/base]; PUT <url>/v2/providers/locations
  std::string omlox_hub_token_file;        // file whose first line is the hub's bearer token; "" = none
  std::string omlox_hub_ca_file;           // PEM CA bundle for https://; "" = system default
  uint32_t omlox_hub_interval_ms = 200;    // at most one push per interval (latest location per tag)
  // Firmware updates (issue 14; daemon/firmware, docs/operations.md "Firmware images").  [restart, all]
  std::string ota_release_keys;            // comma-separated release public key files (KEY.pub); "" = none
  std::string ota_hardware_revisions = "1";// comma-separated hardware revisions of this site's boards
  uint32_t ota_board_rate_bytes_per_s = 64 * 1024;    // image bytes per second to one board
  uint32_t ota_site_rate_bytes_per_s = 1024 * 1024;   // image bytes per second to all boards together
  // (1 MiB to 50 boards in waves 1, 10 %, 100 %: 16 + 16 + 45 s of transfer; bench/README.md)

  bool operator==(const Settings&) const = default;
};

const char* EnrollModeName(EnrollMode m);  // "manual" / "auto"

// The address the HTTP and gRPC ports bind: api_bind, or bind when api_bind is empty.
const std::string& ApiBindAddress(const Settings& s);
// True for an address literal in 127.0.0.0/8 or ::1 (also ::ffff:127.x.y.z); false otherwise,
// including 0.0.0.0 / :: (all interfaces) and text that is not an address.
bool IsLoopbackAddress(std::string_view literal);

// What the command line asked for. Filled by ParseCommandLine.
struct CommandLine {
  std::string config_file;                  // "" = no file
  bool print_config = false;                // print the effective config as TOML and exit
  // --new-gateway-key: when <state_dir>/gateway.key is missing although the database lists approved
  // boards, create a new key anyway (they are locked out until re-provisioned). A one-off start-up
  // decision, not a setting: not in the config file, not reloaded.
  bool new_gateway_key = false;
  std::map<std::string, std::string> flags; // TOML key -> flag value text, for flags given
};

// Parses argv with CLI11. Returns -1 to go on running; otherwise the process exit code (0 after
// --help, 2 for a usage error) with the text already written to `out` / `err`.
int ParseCommandLine(int argc, const char* const* argv, CommandLine* cli, std::ostream& out,
                     std::ostream& err);

// Defaults, then TOML `text` (named `source` in errors), then nothing else. kInvalidArgument with
// every error, one per line, as "source:line:column: key 'k': message".
Status ApplyToml(std::string_view text, const std::string& source, Settings* settings);

// Defaults < cli.config_file < cli.flags, validated; *settings is set only when OK. Errors:
// kNotFound (the file cannot be opened), kInvalidArgument (a bad value, naming where).
Status LoadSettings(const CommandLine& cli, Settings* settings);

// The settings as a TOML document, one commented `key = value` per setting, in table order.
std::string SettingsToToml(const Settings& settings);

struct SettingChange {
  std::string key;
  std::string old_value;  // TOML value text
  std::string new_value;
  bool live;              // applied at reload; false: needs a restart
};
// "a, b,c" -> {"a", "b", "c"} (white space trimmed, empty items skipped).
std::vector<std::string> SplitList(std::string_view text);
// ota_hardware_revisions as numbers; kInvalidArgument naming the item outside 0..65535.
Result<std::vector<uint16_t>> ParseHardwareRevisions(std::string_view text);

std::vector<SettingChange> DiffSettings(const Settings& before, const Settings& after);
// `current` with the live settings of `loaded` applied (what a reload switches to).
Settings ApplyLiveSettings(const Settings& current, const Settings& loaded);

}  // namespace uwb
