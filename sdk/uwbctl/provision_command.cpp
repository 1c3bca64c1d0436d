#include "sdk/uwbctl/provision_command.h"

#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "sdk/uwbctl/api_cli.h"
#include "sdk/uwbctl/provision/provision_flow.h"
#include "sdk/uwbctl/replay_command.h"

namespace uwb {
namespace {

struct ProvisionArgs {
  std::string port;
  std::string role, device_id, gateway, gateway_key_file, wifi_ssid, wifi_password_file;
  uint32_t short_address = 0, pan = 0;
  std::vector<uint32_t> antenna_delay;
  std::vector<std::string> release_key_files;
  uint32_t hardware_revision = 1;
  CLI::Option* hw_opt = nullptr;
  bool no_reboot = false;
  double timeout_s = 3;
  CLI::Option *short_opt = nullptr, *pan_opt = nullptr;
};

int Run(const ProvisionArgs& a) {
  ProvisionRequest r;
  if (!a.role.empty()) r.role = a.role;
  if (!a.device_id.empty()) r.device_id = a.device_id;
  if (a.short_opt->count() > 0) r.short_address = a.short_address;
  if (a.pan_opt->count() > 0) r.pan = a.pan;
  if (!a.antenna_delay.empty()) r.antenna_delay = std::make_pair(a.antenna_delay[0], a.antenna_delay[1]);
  if (!a.gateway.empty()) r.gateway = a.gateway;
  if (!a.gateway_key_file.empty()) {
    const Result<std::string> key = ReadGatewayKeyFile(a.gateway_key_file);
    if (!key.ok()) {
      std::fprintf(stderr, "uwbctl provision: --gateway-key %s\n", key.status().message());
      return kExitBadInput;
    }
    r.gateway_key_hex = *key;
  }
  if (!a.wifi_ssid.empty()) r.wifi_ssid = a.wifi_ssid;
  if (!a.wifi_password_file.empty()) {
    std::ifstream in(a.wifi_password_file);
    if (!in) {
      std::fprintf(stderr, "uwbctl provision: --wifi-password-file %s: cannot be read\n", a.wifi_password_file.c_str());
      return kExitBadInput;
    }
    std::string password;
    std::getline(in, password);
    r.wifi_password = password;
  }
  for (const std::string& f : a.release_key_files) {
    const Result<std::string> key = ReadReleaseKeyFile(f);
    if (!key.ok()) {
      std::fprintf(stderr, "uwbctl provision: --release-key %s\n", key.status().message());
      return kExitBadInput;
    }
    r.release_keys_hex.push_back(*key);
  }
  if (a.hw_opt->count() > 0) r.hardware_revision = a.hardware_revision;
  r.reboot = !a.no_reboot;
  r.timeout = std::chrono::milliseconds(static_cast<int64_t>(a.timeout_s * 1000));

  Result<SerialConsole> console = SerialConsole::Open(a.port);
  if (!console.ok()) {
    std::fprintf(stderr, "uwbctl provision: %s\n", console.status().message());
    return kExitUnreachable;
  }
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  if (!out.ok()) {
    std::fprintf(stderr, "uwbctl provision: %s: %s\n", a.port.c_str(), out.status().message());
    return out.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitUnreachable;
  }
  for (const std::string& c : out->sent) std::fprintf(stderr, "  > %s\n", c.c_str());
  std::printf("before: %s\nafter:  %s\n", out->before.c_str(), out->after.c_str());
  if (r.reboot) std::printf("the board reboots with the new record\n");
  // What the operator matches against the pending entry on the Devices page / `uwbctl devices`.
  std::printf("board id=0x%s key_fingerprint=%s\n", out->device_id.c_str(), out->board_key.c_str());
  return kExitOk;
}

}  // namespace

void AddProvisionCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ProvisionArgs>();
  CLI::App* cmd = app.add_subcommand("provision", "provision a board over its serial console (USB UART)");
  cmd->add_option("--serial,--port", args->port, "the board's serial device, e.g. /dev/ttyUSB0")->required();
  cmd->add_option("--role", args->role, "anchor or tag")->check(CLI::IsMember({"anchor", "tag"}));
  cmd->add_option("--device-id", args->device_id, "the board's device id, 16 hex digits");
  args->short_opt = cmd->add_option("--short", args->short_address, "short address (0: the gateway assigns one)")
                        ->check(CLI::Range(0, 65535));
  args->pan_opt = cmd->add_option("--pan", args->pan, "PAN id")->check(CLI::Range(0, 65535));
  cmd->add_option("--antenna-delay", args->antenna_delay, "TX,RX antenna delays in device ticks")
      ->delimiter(',')
      ->expected(2)
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--gateway", args->gateway, "the gateway's A.B.C.D:PORT, or none");
  cmd->add_option("--gateway-key", args->gateway_key_file, "uwbd's gateway.pub (the gateway's public key)");
  cmd->add_option("--wifi-ssid", args->wifi_ssid, "Wi-Fi network name (no spaces)");
  cmd->add_option("--wifi-password-file", args->wifi_password_file, "a file whose first line is the Wi-Fi password");
  cmd->add_option("--release-key", args->release_key_files,
                  "a release public key file (KEY.pub of `uwbctl firmware keygen`: 64 hex digits); "
                  "repeat for a second key; replaces the board's release keys")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  args->hw_opt = cmd->add_option("--hardware-revision", args->hardware_revision,
                                 "the board's hardware revision (OTA images must match)")
                     ->check(CLI::Range(1, 65535));
  cmd->add_flag("--no-reboot", args->no_reboot, "save but do not reboot the board");
  cmd->add_option("--timeout", args->timeout_s, "seconds to wait for each reply (default 3)")->check(CLI::Range(0.1, 60.0));
  cmd->callback([args, exit_code] { *exit_code = Run(*args); });
}

}  // namespace uwb
