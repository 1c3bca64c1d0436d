// `uwbctl devices list|get|approve|reject|identify`: boards, their enrollment, firmware and OTA state.
#include <algorithm>
#include <cctype>
#include <string_view>
#include <iostream>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct DeviceArgs {
  ApiCliOptions api;
  uint64_t id = 0;
  std::string role, state;
  uint32_t duration_ms = 0;
};

std::string StateName(api::DeviceState s) {
  switch (s) {
    case api::DEVICE_STATE_PENDING: return "pending";
    case api::DEVICE_STATE_APPROVED: return "approved";
    case api::DEVICE_STATE_REJECTED: return "rejected";
    default: return "?";
  }
}

std::string RoleName(api::Role r) {
  return r == api::ROLE_TAG ? "tag" : r == api::ROLE_ANCHOR ? "anchor" : "-";
}

// "downloading", "rolled_back": the DeviceOtaState name without its prefix, lower case.
std::string OtaStateName(api::DeviceOtaState s) {
  constexpr std::string_view kPrefix = "DEVICE_OTA_STATE_";
  std::string name = api::DeviceOtaState_IsValid(s) ? api::DeviceOtaState_Name(s) : "DEVICE_OTA_STATE_UNSPECIFIED";
  if (name.compare(0, kPrefix.size(), kPrefix) == 0) name.erase(0, kPrefix.size());
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

// The OTA column: "-" (no OtaStatus since uwbd started), "downloading 37%", "failed HASH_MISMATCH",
// "applied".
std::string OtaText(const api::Device& d) {
  if (!d.has_ota()) return "-";
  const api::DeviceOta& o = d.ota();
  std::string t = OtaStateName(o.state());
  if (o.state() == api::DEVICE_OTA_STATE_DOWNLOADING) {
    if (o.image_size_bytes() > 0) {
      const uint64_t held = std::min<uint64_t>(o.bytes_received(), o.image_size_bytes());
      t += " " + std::to_string(held * 100 / o.image_size_bytes()) + "%";
    } else {
      t += " " + std::to_string(o.bytes_received()) + " B";
    }
  }
  if (!o.error().empty()) t += " " + o.error();
  return t;
}

std::vector<std::string> Row(const api::Device& d) {
  return {BoardIdText(d.id()), StateName(d.state()), RoleName(d.role()), d.key_fingerprint(),
          d.has_short_address() ? std::to_string(d.short_address()) : "-", d.firmware_version(),
          std::to_string(d.acked_revision()), OtaText(d)};
}

const std::vector<std::string> kHeader = {"ID", "STATE", "ROLE", "FINGERPRINT", "SHORT_ADDR", "FIRMWARE", "ACKED_REV", "OTA"};

// `devices get`: the row's fields one per line, with the OTA details.
void PrintDevice(const api::Device& d) {
  std::cout << "id:               " << BoardIdText(d.id()) << "\n"
            << "state:            " << StateName(d.state()) << "\n"
            << "role:             " << RoleName(d.role()) << "\n"
            << "fingerprint:      " << d.key_fingerprint() << "\n"
            << "short address:    " << (d.has_short_address() ? std::to_string(d.short_address()) : "-") << "\n"
            << "firmware:         " << (d.firmware_version().empty() ? "-" : d.firmware_version()) << "\n"
            << "hardware:         " << (d.hardware_revision().empty() ? "-" : d.hardware_revision()) << "\n"
            << "acked revision:   " << d.acked_revision() << "\n"
            << "ota:              " << OtaText(d) << "\n";
  if (!d.has_ota()) return;
  const api::DeviceOta& o = d.ota();
  std::cout << "ota image:        " << o.image_id() << (o.image_version().empty() ? "" : " (" + o.image_version() + ")")
            << "\n"
            << "ota bytes:        " << o.bytes_received() << " of "
            << (o.image_size_bytes() > 0 ? std::to_string(o.image_size_bytes()) : std::string("?")) << "\n"
            << "ota running:      " << (o.running_version().empty() ? "-" : o.running_version()) << "\n";
  if (!o.error_detail().empty()) std::cout << "ota error detail: " << o.error_detail() << "\n";
  std::cout << "ota updated (ms): " << o.updated_ms() << "\n";
}

}  // namespace

void AddDevicesCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DeviceArgs>();
  CLI::App* cmd = app.add_subcommand("devices", "List boards, approve or reject enrollment");
  cmd->require_subcommand(1);

  CLI::App* list = cmd->add_subcommand("list", "List the boards");
  AddApiFlags(list, &args->api);
  list->add_option("--state", args->state, "pending|approved|rejected")
      ->check(CLI::IsMember({"pending", "approved", "rejected"}));
  list->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::ListDevicesRequest req;
    if (args->state == "pending") req.set_state(api::DEVICE_STATE_PENDING);
    if (args->state == "approved") req.set_state(api::DEVICE_STATE_APPROVED);
    if (args->state == "rejected") req.set_state(api::DEVICE_STATE_REJECTED);
    auto ctx = c->NewContext();
    api::ListDevicesResponse res;
    if ((*exit_code = ReportStatus("devices list", c->devices().ListDevices(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const auto& d : res.devices()) rows.push_back(Row(d));
    PrintTable(kHeader, rows);
  });

  CLI::App* get = cmd->add_subcommand("get", "Show one board, with its firmware and OTA state");
  AddApiFlags(get, &args->api);
  get->add_option("id", args->id, "device id (0x hex or decimal)")->required()->transform(BoardIdArg());
  get->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::GetDeviceRequest req;
    req.set_id(args->id);
    auto ctx = c->NewContext();
    api::Device res;
    if ((*exit_code = ReportStatus("devices get", c->devices().GetDevice(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintDevice(res);
  });

  CLI::App* approve = cmd->add_subcommand("approve", "Approve a pending board");
  AddApiFlags(approve, &args->api);
  approve->add_option("id", args->id, "device id (0x hex or decimal)")->required()->transform(BoardIdArg());
  approve->add_option("--role", args->role, "tag|anchor (default: what the board asked for)")
      ->check(CLI::IsMember({"tag", "anchor"}));
  approve->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::ApproveDeviceRequest req;
    req.set_id(args->id);
    if (args->role == "tag") req.set_role(api::ROLE_TAG);
    if (args->role == "anchor") req.set_role(api::ROLE_ANCHOR);
    auto ctx = c->NewContext();
    api::DeviceResponse res;
    if ((*exit_code = ReportStatus("devices approve", c->devices().ApproveDevice(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintTable(kHeader, {Row(res.device())});
  });

  CLI::App* reject = cmd->add_subcommand("reject", "Reject a board (also an approved one)");
  AddApiFlags(reject, &args->api);
  reject->add_option("id", args->id, "device id (0x hex or decimal)")->required()->transform(BoardIdArg());
  reject->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::RejectDeviceRequest req;
    req.set_id(args->id);
    auto ctx = c->NewContext();
    api::DeviceResponse res;
    if ((*exit_code = ReportStatus("devices reject", c->devices().RejectDevice(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintTable(kHeader, {Row(res.device())});
  });

  CLI::App* identify = cmd->add_subcommand("identify", "Make a board blink its LED");
  AddApiFlags(identify, &args->api);
  identify->add_option("id", args->id, "device id (0x hex or decimal)")->required()->transform(BoardIdArg());
  identify->add_option("--duration-ms", args->duration_ms, "how long (default 5000)");
  identify->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::IdentifyDeviceRequest req;
    req.set_id(args->id);
    req.set_duration_ms(args->duration_ms);
    auto ctx = c->NewContext();
    api::CommandResponse res;
    if ((*exit_code = ReportStatus("devices identify", c->devices().IdentifyDevice(ctx.get(), req, &res))) != 0) {
      return;
    }
    if (args->api.json) return PrintJson(res);
    std::cout << "sent\n";
  });
}

}  // namespace uwb
