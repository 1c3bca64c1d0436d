// `uwbctl rollout create|list|show|pause|resume|abort`: firmware rollouts (issue 14).
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "core/common/status.h"
#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct RolloutArgs {
  ApiCliOptions api;
  uint32_t id = 0;
  uint32_t image_id = 0;
  std::string role, hardware;
  std::vector<uint64_t> boards;
  std::string waves;
  double max_failure_ratio = -1;
  uint32_t max_anchors_down = 0, download_timeout_s = 0, apply_timeout_s = 0, apply_delay_ms = 0;
  bool paused = false;
  std::string apply_at;
};

// --apply-at: ms since the Unix epoch ("1798000000000"), seconds from now ("+300"), or a UTC time
// ("2026-12-22T10:00:00Z", the Z optional). The wall-clock ms, or an error naming the form.
Result<int64_t> ParseApplyAt(const std::string& text) {
  const auto bad = [&] {
    return Status(StatusCode::kInvalidArgument, "--apply-at \"" + text +
                                                    "\": use ms since the Unix epoch, +SECONDS from now, or "
                                                    "YYYY-MM-DDTHH:MM:SSZ (UTC)");
  };
  if (text.empty()) return bad();
  char* end = nullptr;
  if (text[0] == '+') {
    const long long s = std::strtoll(text.c_str() + 1, &end, 10);
    if (text.size() == 1 || *end != '\0' || s < 0 || s > 366LL * 24 * 3600) return bad();
    const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::system_clock::now().time_since_epoch()).count();
    return now_ms + s * 1000;
  }
  if (text.find('-') == std::string::npos) {
    const long long ms = std::strtoll(text.c_str(), &end, 10);
    if (*end != '\0' || ms <= 0) return bad();
    return int64_t{ms};
  }
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return bad();
  std::string rest;
  in >> rest;
  if (!rest.empty() && rest != "Z") return bad();
  return int64_t{timegm(&tm)} * 1000;
}

std::string Lower(std::string s, const std::string& prefix) {
  if (s.rfind(prefix, 0) == 0) s = s.substr(prefix.size());
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string TargetText(const api::RolloutTarget& t) {
  if (t.has_boards()) return std::to_string(t.boards().board_ids_size()) + " boards";
  if (!t.hardware_revision().empty()) return "hw " + t.hardware_revision();
  return "role " + t.role();
}

std::vector<std::string> Row(const api::Rollout& r) {
  std::string progress;
  for (const auto& w : r.wave_progress()) {
    if (!progress.empty()) progress += " ";
    progress += std::to_string(w.succeeded() + w.skipped()) + "/" + std::to_string(w.boards());
    if (w.failed() > 0) progress += "(" + std::to_string(w.failed()) + "!)";
  }
  return {std::to_string(r.id()), Lower(api::RolloutState_Name(r.state()), "ROLLOUT_STATE_"),
          std::to_string(r.image_id()) + " " + r.image_version(), TargetText(r.target()),
          std::to_string(r.current_wave()) + "/" + std::to_string(r.wave_progress_size()), progress, r.reason()};
}

const std::vector<std::string> kHeader = {"ID", "STATE", "IMAGE", "TARGET", "WAVE", "DONE/BOARDS PER WAVE", "REASON"};

void Show(const api::Rollout& r) {
  PrintTable(kHeader, {Row(r)});
  if (r.apply_not_before_ms() != 0) {
    const std::time_t s = static_cast<std::time_t>(r.apply_not_before_ms() / 1000);
    std::tm tm{};
    gmtime_r(&s, &tm);
    std::cout << "apply at " << std::put_time(&tm, "%Y-%m-%dT%H:%M:%SZ") << " (" << r.apply_not_before_ms() << " ms)\n";
  }
  std::cout << "\n";
  std::vector<std::vector<std::string>> rows;
  for (const auto& b : r.boards()) {
    rows.push_back({BoardIdText(b.board_id()), std::to_string(b.wave()), b.anchor() ? "anchor" : "tag",
                    Lower(api::BoardRolloutState_Name(b.state()), "BOARD_ROLLOUT_STATE_"), b.from_version(),
                    std::to_string(b.bytes_received()), b.reason()});
  }
  PrintTable({"BOARD", "WAVE", "ROLE", "STATE", "FROM", "BYTES", "REASON"}, rows);
}

// pause / resume / abort
void AddAction(CLI::App* cmd, const std::shared_ptr<RolloutArgs>& args, int* exit_code, const std::string& name,
               const std::string& help,
               grpc::Status (api::RolloutService::Stub::*call)(grpc::ClientContext*, const api::RolloutActionRequest&,
                                                              api::Rollout*)) {
  CLI::App* sub = cmd->add_subcommand(name, help);
  AddApiFlags(sub, &args->api);
  sub->add_option("id", args->id, "rollout id")->required();
  sub->callback([args, exit_code, name, call] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::RolloutActionRequest req;
    req.set_id(args->id);
    auto ctx = c->NewContext();
    api::Rollout res;
    if ((*exit_code = ReportStatus("rollout " + name, (c->rollouts().*call)(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    PrintTable(kHeader, {Row(res)});
  });
}

}  // namespace

void AddRolloutCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RolloutArgs>();
  CLI::App* cmd = app.add_subcommand("rollout", "Firmware rollouts: create, list, show, pause, resume, abort");
  cmd->require_subcommand(1);

  CLI::App* create = cmd->add_subcommand("create", "Roll an uploaded image out to boards, in waves");
  AddApiFlags(create, &args->api);
  create->add_option("--image", args->image_id, "image id (uwbctl firmware list)")->required();
  auto* role = create->add_option("--role", args->role, "every board of this role")->check(CLI::IsMember({"tag", "anchor"}));
  auto* hw = create->add_option("--hardware", args->hardware, "every board of this hardware revision");
  auto* boards = create->add_option("--boards", args->boards, "these boards (0x hex or decimal), comma-separated")
                     ->delimiter(',')
                     ->transform(BoardIdArg());
  role->excludes(hw)->excludes(boards);
  hw->excludes(boards);
  create->add_option("--waves", args->waves, "wave sizes, cumulative, e.g. 1,10%,100% (the default)");
  create->add_option("--max-failure-ratio", args->max_failure_ratio, "0..1 per wave (default 0.1)")
      ->check(CLI::Range(0.0, 1.0));
  create->add_option("--max-anchors-down", args->max_anchors_down, "anchors per site rebooting at once (default 1)");
  create->add_option("--download-timeout-s", args->download_timeout_s, "offer -> verified image (default 900)");
  create->add_option("--apply-timeout-s", args->apply_timeout_s, "apply -> health check passed (default 300)");
  create->add_option("--apply-delay-ms", args->apply_delay_ms, "the boards' reboot delay after the apply");
  create->add_flag("--paused", args->paused, "create it pending; `uwbctl rollout resume ID` starts it");
  create->add_option("--apply-at", args->apply_at,
                     "the boards reboot into the image at this time, not before (they download and wait ready): "
                     "ms since the Unix epoch, +SECONDS from now, or YYYY-MM-DDTHH:MM:SSZ; excludes --apply-delay-ms");
  create->callback([args, exit_code] {
    if (args->role.empty() && args->hardware.empty() && args->boards.empty()) {
      std::cerr << "uwbctl: rollout create: one of --role, --hardware or --boards is required\n";
      *exit_code = kExitUsage;
      return;
    }
    int64_t apply_at = 0;
    if (!args->apply_at.empty()) {
      Result<int64_t> t = ParseApplyAt(args->apply_at);
      if (!t.ok()) {
        std::cerr << "uwbctl: rollout create: " << t.status().message() << "\n";
        *exit_code = kExitUsage;
        return;
      }
      apply_at = *t;
    }
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::CreateRolloutRequest req;
    req.set_apply_not_before_ms(apply_at);
    req.set_image_id(args->image_id);
    if (!args->role.empty()) req.mutable_target()->set_role(args->role);
    if (!args->hardware.empty()) req.mutable_target()->set_hardware_revision(args->hardware);
    for (uint64_t b : args->boards) req.mutable_target()->mutable_boards()->add_board_ids(b);
    req.set_waves(args->waves);
    if (args->max_failure_ratio >= 0) req.mutable_max_failure_ratio()->set_value(args->max_failure_ratio);
    req.set_max_anchors_down(args->max_anchors_down);
    req.set_download_timeout_s(args->download_timeout_s);
    req.set_apply_timeout_s(args->apply_timeout_s);
    req.set_apply_delay_ms(args->apply_delay_ms);
    req.set_start_paused(args->paused);
    auto ctx = c->NewContext();
    api::Rollout res;
    if ((*exit_code = ReportStatus("rollout create", c->rollouts().CreateRollout(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    Show(res);
  });

  CLI::App* list = cmd->add_subcommand("list", "List the rollouts");
  AddApiFlags(list, &args->api);
  list->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::ListRolloutsResponse res;
    if ((*exit_code = ReportStatus("rollout list", c->rollouts().ListRollouts(ctx.get(), {}, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const auto& r : res.rollouts()) rows.push_back(Row(r));
    PrintTable(kHeader, rows);
  });

  CLI::App* show = cmd->add_subcommand("show", "A rollout's waves and every board's state and failure reason");
  AddApiFlags(show, &args->api);
  show->add_option("id", args->id, "rollout id")->required();
  show->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::GetRolloutRequest req;
    req.set_id(args->id);
    auto ctx = c->NewContext();
    api::Rollout res;
    if ((*exit_code = ReportStatus("rollout show", c->rollouts().GetRollout(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    Show(res);
  });

  AddAction(cmd, args, exit_code, "pause", "Stop new offers and applies", &api::RolloutService::Stub::PauseRollout);
  AddAction(cmd, args, exit_code, "resume", "Continue a paused (or pending) rollout",
            &api::RolloutService::Stub::ResumeRollout);
  AddAction(cmd, args, exit_code, "abort", "End it; boards not yet confirmed roll back",
            &api::RolloutService::Stub::AbortRollout);
}

}  // namespace uwb
