// `uwbctl config show|set`: schedule and filter settings of the site.
#include <google/protobuf/util/json_util.h>

#include <iostream>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct ConfigArgs {
  ApiCliOptions api;
  std::string json_patch;
};

}  // namespace

void AddConfigCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ConfigArgs>();
  CLI::App* cmd = app.add_subcommand("config", "Show or change the site's schedule and filter settings");
  cmd->require_subcommand(1);

  CLI::App* show = cmd->add_subcommand("show", "Print the settings, the latest revision and the boards' ack state");
  AddApiFlags(show, &args->api);
  show->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::SettingsResponse res;
    if ((*exit_code = ReportStatus("config show", c->config().GetSettings(ctx.get(), {}, &res))) != 0) return;
    auto ctx2 = c->NewContext();
    api::GetConfigStatusResponse status;
    if ((*exit_code = ReportStatus("config show", c->config().GetConfigStatus(ctx2.get(), {}, &status))) != 0) return;
    if (args->api.json) {
      PrintJson(res);
      PrintJson(status);
      return;
    }
    std::string text;
    google::protobuf::util::JsonPrintOptions o;
    o.preserve_proto_field_names = true;
    o.add_whitespace = true;
    (void)google::protobuf::util::MessageToJsonString(res.settings(), &text, o);
    std::cout << "revision " << res.config_revision() << "\n" << text;
    std::vector<std::vector<std::string>> rows;
    for (const auto& b : status.boards()) {
      rows.push_back({std::to_string(b.device_id()), std::to_string(b.acked_revision()), b.up_to_date() ? "yes" : "no",
                      b.refused() ? b.error() : ""});
    }
    PrintTable({"DEVICE", "ACKED_REV", "UP_TO_DATE", "REFUSED"}, rows);
  });

  CLI::App* set = cmd->add_subcommand("set", "Change settings: a JSON object with the members to change");
  AddApiFlags(set, &args->api);
  set->add_option("json", args->json_patch, R"(e.g. '{"rate_hz": 20, "filter": {"gate_sigma": 4}}')")->required();
  set->callback([args, exit_code] {
    api::UpdateSettingsRequest req;
    const auto parsed = google::protobuf::util::JsonStringToMessage(args->json_patch, req.mutable_settings());
    if (!parsed.ok()) {
      std::cerr << "uwbctl: config set: " << parsed.message() << "\n";
      *exit_code = kExitBadInput;
      return;
    }
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::SettingsResponse res;
    if ((*exit_code = ReportStatus("config set", c->config().UpdateSettings(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::cout << "ok, revision " << res.config_revision() << "\n";
  });
}

}  // namespace uwb
