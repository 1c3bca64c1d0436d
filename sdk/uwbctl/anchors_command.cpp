// `uwbctl anchors list|add|set|rm|import|export`: the survey through uwbd's API.
#include <fstream>
#include <iostream>
#include <sstream>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct AnchorArgs {
  ApiCliOptions api;
  std::string id;
  double x = 0, y = 0, z = 0;
  uint32_t antenna_delay = 0;
  uint64_t device = 0;
  std::string notes, method, file;
  int64_t expected_version = 0;
};

std::vector<std::string> Row(const api::Anchor& a) {
  return {a.id(), FormatNumber(a.x_m()), FormatNumber(a.y_m()), FormatNumber(a.z_m()),
          std::to_string(a.antenna_delay_ticks()), a.device_id() ? BoardIdText(a.device_id()) : "-",
          std::to_string(a.version()), a.notes()};
}

const std::vector<std::string> kHeader = {"ID", "X_M", "Y_M", "Z_M", "DELAY", "DEVICE", "VERSION", "NOTES"};

}  // namespace

void AddAnchorsCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<AnchorArgs>();
  CLI::App* cmd = app.add_subcommand("anchors", "List and edit the anchor survey");
  cmd->require_subcommand(1);

  CLI::App* list = cmd->add_subcommand("list", "List the anchors");
  AddApiFlags(list, &args->api);
  list->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::ListAnchorsResponse res;
    const grpc::Status st = c->anchors().ListAnchors(ctx.get(), {}, &res);
    if ((*exit_code = ReportStatus("anchors list", st)) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const auto& a : res.anchors()) rows.push_back(Row(a));
    PrintTable(kHeader, rows);
  });

  CLI::App* add = cmd->add_subcommand("add", "Add an anchor");
  AddApiFlags(add, &args->api);
  add->add_option("id", args->id, "anchor id")->required();
  add->add_option("x", args->x, "x, m")->required();
  add->add_option("y", args->y, "y, m")->required();
  add->add_option("z", args->z, "z, m")->required();
  add->add_option("--antenna-delay", args->antenna_delay, "DW3000 ticks (default 16385)");
  add->add_option("--device", args->device, "id of the board at this anchor (0x hex or decimal)")->transform(BoardIdArg());
  add->add_option("--notes", args->notes, "free text");
  add->add_option("--method", args->method, "how it was surveyed");
  add->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::CreateAnchorRequest req;
    api::Anchor* a = req.mutable_anchor();
    a->set_id(args->id);
    a->set_x_m(args->x);
    a->set_y_m(args->y);
    a->set_z_m(args->z);
    a->set_antenna_delay_ticks(args->antenna_delay);
    a->set_device_id(args->device);
    a->set_notes(args->notes);
    a->set_method(args->method);
    auto ctx = c->NewContext();
    api::AnchorResponse res;
    if ((*exit_code = ReportStatus("anchors add", c->anchors().CreateAnchor(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintTable(kHeader, {Row(res.anchor())});
  });

  CLI::App* set = cmd->add_subcommand("set", "Change some fields of an anchor");
  AddApiFlags(set, &args->api);
  set->add_option("id", args->id, "anchor id")->required();
  auto* ox = set->add_option("--x", args->x, "x, m");
  auto* oy = set->add_option("--y", args->y, "y, m");
  auto* oz = set->add_option("--z", args->z, "z, m");
  auto* od = set->add_option("--antenna-delay", args->antenna_delay, "DW3000 ticks");
  auto* odev = set->add_option("--device", args->device, "board id, 0x hex or decimal (0: none)")->transform(BoardIdArg());
  auto* on = set->add_option("--notes", args->notes, "free text");
  set->add_option("--expected-version", args->expected_version, "fail unless the anchor is at this version");
  set->callback([args, exit_code, ox, oy, oz, od, odev, on] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::UpdateAnchorRequest req;
    req.set_id(args->id);
    if (ox->count()) req.mutable_x_m()->set_value(args->x);
    if (oy->count()) req.mutable_y_m()->set_value(args->y);
    if (oz->count()) req.mutable_z_m()->set_value(args->z);
    if (od->count()) req.mutable_antenna_delay_ticks()->set_value(args->antenna_delay);
    if (odev->count()) req.mutable_device_id()->set_value(args->device);
    if (on->count()) req.mutable_notes()->set_value(args->notes);
    req.set_expected_version(args->expected_version);
    auto ctx = c->NewContext();
    api::AnchorResponse res;
    if ((*exit_code = ReportStatus("anchors set", c->anchors().UpdateAnchor(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintTable(kHeader, {Row(res.anchor())});
  });

  CLI::App* rm = cmd->add_subcommand("rm", "Delete an anchor");
  AddApiFlags(rm, &args->api);
  rm->add_option("id", args->id, "anchor id")->required();
  rm->add_option("--expected-version", args->expected_version, "fail unless the anchor is at this version");
  rm->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::DeleteAnchorRequest req;
    req.set_id(args->id);
    req.set_expected_version(args->expected_version);
    auto ctx = c->NewContext();
    google::protobuf::Empty res;
    *exit_code = ReportStatus("anchors rm", c->anchors().DeleteAnchor(ctx.get(), req, &res));
  });

  CLI::App* imp = cmd->add_subcommand("import", "Add the anchors of a survey CSV that are not yet surveyed");
  AddApiFlags(imp, &args->api);
  imp->add_option("file", args->file, "CSV with header id,x,y,z[,antenna_delay][,device]")->required();
  imp->callback([args, exit_code] {
    std::ifstream in(args->file, std::ios::binary);
    if (!in) {
      std::cerr << "uwbctl: cannot read " << args->file << "\n";
      *exit_code = kExitBadInput;
      return;
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::ImportAnchorsRequest req;
    req.set_csv(ss.str());
    auto ctx = c->NewContext();
    api::ImportAnchorsResponse res;
    if ((*exit_code = ReportStatus("anchors import", c->anchors().ImportAnchors(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::cout << "added " << res.added_size() << ", kept " << res.kept_existing_size() << " existing\n";
  });

  CLI::App* exp = cmd->add_subcommand("export", "Write the survey as CSV (stdout or --out)");
  AddApiFlags(exp, &args->api);
  exp->add_option("--out", args->file, "output file (default stdout)");
  exp->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::ExportAnchorsResponse res;
    if ((*exit_code = ReportStatus("anchors export", c->anchors().ExportAnchors(ctx.get(), {}, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    if (args->file.empty()) {
      std::cout << res.csv();
      return;
    }
    std::ofstream out(args->file, std::ios::binary);
    out << res.csv();
    if (!out) {
      std::cerr << "uwbctl: cannot write " << args->file << "\n";
      *exit_code = kExitOutput;
    }
  });
}

}  // namespace uwb
