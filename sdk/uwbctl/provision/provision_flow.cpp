#include "sdk/uwbctl/provision/provision_flow.h"

#include <cctype>
#include <fstream>
#include <sstream>

namespace uwb {
namespace {

std::string Masked(const std::string& command) {
  static const std::string kPassword = "set wifi_password ";
  if (command.compare(0, kPassword.size(), kPassword) == 0) return kPassword + "********";
  return command;
}

}  // namespace

std::vector<std::string> ProvisionCommands(const ProvisionRequest& r) {
  std::vector<std::string> out;
  if (r.role) out.push_back("set role " + *r.role);
  if (r.device_id) out.push_back("set device_id " + *r.device_id);
  if (r.short_address) out.push_back("set short " + std::to_string(*r.short_address));
  if (r.pan) out.push_back("set pan " + std::to_string(*r.pan));
  if (r.antenna_delay)
    out.push_back("set antenna_delay " + std::to_string(r.antenna_delay->first) + " " +
                  std::to_string(r.antenna_delay->second));
  if (r.gateway) out.push_back("set gateway " + *r.gateway);
  if (r.gateway_key_hex) out.push_back("set gateway_key " + *r.gateway_key_hex);
  if (r.wifi_ssid) out.push_back("set wifi_ssid " + *r.wifi_ssid);
  if (r.wifi_password) out.push_back(r.wifi_password->empty() ? "set wifi_password" : "set wifi_password " + *r.wifi_password);
  if (r.hardware_revision) out.push_back("set hardware_revision " + std::to_string(*r.hardware_revision));
  if (!r.release_keys_hex.empty()) {
    out.push_back("clear release_keys");
    for (size_t i = 0; i < r.release_keys_hex.size(); ++i)
      out.push_back("set release_key " + std::to_string(i) + " " + r.release_keys_hex[i]);
  }
  return out;
}

Result<ProvisionOutcome> RunProvisioning(SerialConsole& console, const ProvisionRequest& request) {
  ProvisionOutcome out;
  Result<std::string> show = console.Command("show", request.timeout);
  if (!show.ok()) return Status(show.status().code(), "show: " + std::string(show.status().message()));
  out.before = *show;
  if (request.release_keys_hex.size() > 2)
    return Status(StatusCode::kInvalidArgument, "at most 2 release keys (a current and a next one)");
  out.sent.push_back("discard");
  if (const Result<std::string> d = console.Command("discard", request.timeout); !d.ok())
    return Status(d.status().code(), "discard: " + std::string(d.status().message()));
  for (const std::string& c : ProvisionCommands(request)) {
    out.sent.push_back(Masked(c));
    const Result<std::string> reply = console.Command(c, request.timeout);
    if (!reply.ok()) {
      return Status(reply.status().code(), "'" + Masked(c) + "' refused, nothing saved: " + std::string(reply.status().message()));
    }
  }
  out.sent.push_back("save");
  if (const Result<std::string> saved = console.Command("save", request.timeout); !saved.ok())
    return Status(saved.status().code(), "save: " + std::string(saved.status().message()));
  show = console.Command("show", request.timeout);
  if (!show.ok()) return Status(show.status().code(), "show after save: " + std::string(show.status().message()));
  out.after = *show;
  // device_id comes before the (free-text) Wi-Fi SSID, board_key after it.
  out.device_id = ShowField(out.after, "device_id", false);
  out.board_key = ShowField(out.after, "board_key", true);
  if (request.reboot) {
    out.sent.push_back("reboot");
    if (const Result<std::string> r = console.Command("reboot", request.timeout); !r.ok())
      return Status(r.status().code(), "reboot: " + std::string(r.status().message()));
  }
  return out;
}

std::string ShowField(const std::string& show, const std::string& key, bool last) {
  const std::string needle = " " + key + "=";
  const size_t at = last ? show.rfind(needle) : show.find(needle);
  if (at == std::string::npos) return "";
  const size_t start = at + needle.size();
  return show.substr(start, show.find(' ', start) - start);
}

namespace {

// 64 hex digits in `path`, whitespace around allowed; `what` names the expected content.
Result<std::string> ReadHexKeyFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) return Status(StatusCode::kInvalidArgument, path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text;
  for (char c : ss.str())
    if (!std::isspace(static_cast<unsigned char>(c))) text.push_back(c);
  if (text.size() != 64) {
    return Status(StatusCode::kInvalidArgument,
                  path + ": expected " + what + " as 64 hex digits, got " + std::to_string(text.size()) + " characters");
  }
  for (char& c : text) {
    if (!std::isxdigit(static_cast<unsigned char>(c)))
      return Status(StatusCode::kInvalidArgument, path + ": not hex: '" + std::string(1, c) + "'");
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return text;
}

}  // namespace

Result<std::string> ReadGatewayKeyFile(const std::string& path) {
  return ReadHexKeyFile(path, "the gateway's public key (uwbd's gateway.pub)");
}

Result<std::string> ReadReleaseKeyFile(const std::string& path) {
  return ReadHexKeyFile(path, "a release public key (Ed25519, `uwbctl firmware keygen`'s KEY.pub)");
}

}  // namespace uwb
