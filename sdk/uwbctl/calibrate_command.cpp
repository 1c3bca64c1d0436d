// `uwbctl calibrate`: start a calibration run (issue 13), watch its progress, print the result
// table, and with --accept accept it (all acceptable anchors, or --accept-anchor ID ...).
// `uwbctl calibrate --run N` shows (and with --accept accepts) an existing run instead of starting
// one. `uwbctl calibrate list [--limit N]` lists the runs uwbd keeps (newest first, across
// restarts); `uwbctl calibrate show ID` prints one of them. `uwbctl calibrate tag --tag ID --at X,Y,Z [--duration 10] [--accept [--force]]`: calibrate a
// tag's antenna delay at a surveyed point (progress lines, the per-anchor residuals, the proposal),
// and with --accept send it to the tag and wait for its ack (--ack-timeout s). A flagged result
// ("tag moved or wrong point") is not accepted without --force (exit 7). `uwbctl calibrate tag
// --list [--tag ID] [--limit N]` lists the kept tag calibrations (newest first, across restarts). Exit codes as every API subcommand (api_cli.h); a run that FAILED exits kExitConflict (7)
// with its message; --accept with anchors that are not acceptable exits 2 naming them.
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <thread>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct CalibrateArgs {
  ApiCliOptions api;
  uint32_t run = 0;
  uint32_t rounds = 10;
  std::vector<std::string> anchors;
  bool delays = false, self_survey = false, three_d = false, align = false;
  std::string origin, plus_x, plus_y;
  double timeout_s = 0;
  bool accept = false;
  std::vector<std::string> accept_anchors;
  bool quiet = false;
};

const char* StateText(api::CalibrationState s) {
  switch (s) {
    case api::CALIBRATION_STATE_PLANNED: return "planned";
    case api::CALIBRATION_STATE_PUSHING: return "pushing";
    case api::CALIBRATION_STATE_COLLECTING: return "collecting";
    case api::CALIBRATION_STATE_SOLVING: return "solving";
    case api::CALIBRATION_STATE_DONE: return "done";
    case api::CALIBRATION_STATE_FAILED: return "failed";
    default: return "unknown";
  }
}

bool Finished(const api::CalibrationRun& r) {
  return r.state() == api::CALIBRATION_STATE_DONE || r.state() == api::CALIBRATION_STATE_FAILED;
}

void PrintResult(const api::CalibrationRun& r) {
  std::cout << "run " << r.run_id() << ": " << StateText(r.state()) << ", " << r.pairs_heard() << "/"
            << r.pairs_expected() << " pairs, " << r.samples() << " ranges, ranging " << FormatNumber(r.ranging_s(), 2)
            << " s: " << r.message() << "\n";
  if (r.state() != api::CALIBRATION_STATE_DONE) return;
  std::vector<std::vector<std::string>> rows;
  for (const api::CalibrationAnchor& a : r.anchors()) {
    std::string flags;
    for (const std::string& f : a.flags()) flags += (flags.empty() ? "" : ",") + f;
    rows.push_back({a.anchor_id(), std::to_string(a.antenna_delay_ticks()),
                    a.delay_estimated() ? std::to_string(a.proposed_delay_ticks()) : "-",
                    a.delay_estimated() ? FormatNumber(a.delay_error_ticks(), 1) + " +- " + FormatNumber(a.delay_sigma_ticks(), 1) : "-",
                    a.position_estimated() ? FormatNumber(a.proposed_x_m(), 3) + "," + FormatNumber(a.proposed_y_m(), 3) + "," +
                                                 FormatNumber(a.proposed_z_m(), 3)
                                           : "-",
                    std::to_string(a.pairs()), FormatNumber(a.residual_rms_m() * 100, 1), flags.empty() ? "-" : flags,
                    a.accepted() ? "accepted" : a.acceptable() ? "yes" : "no"});
  }
  PrintTable({"ANCHOR", "DELAY", "PROPOSED", "ERROR_TICKS", "PROPOSED_XYZ_M", "PAIRS", "RESID_CM", "FLAGS", "ACCEPTABLE"},
             rows);
  for (const api::CalibrationAnchor& a : r.anchors())
    if (!a.note().empty()) std::cout << "  " << a.anchor_id() << ": " << a.note() << "\n";
  if (!r.frame().empty()) std::cout << "  positions in " << r.frame() << " frame\n";
  for (const std::string& p : r.problems()) std::cout << "  problem: " << p << "\n";
}

struct TagArgs {
  ApiCliOptions api;
  uint64_t tag = 0;
  std::vector<double> at;
  double duration_s = 10;
  uint32_t calibration = 0;
  bool accept = false, force = false, quiet = false, list = false;
  double ack_timeout_s = 10;
  uint32_t limit = 20;
};

// "2026-12-22 09:41:07" (UTC) of a wall-clock ms, "-" for 0.
std::string WallText(int64_t ms) {
  if (ms <= 0) return "-";
  const std::time_t t = std::time_t(ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

const char* TagStateText(api::TagCalibrationState s) {
  switch (s) {
    case api::TAG_CALIBRATION_STATE_COLLECTING: return "collecting";
    case api::TAG_CALIBRATION_STATE_DONE: return "done";
    case api::TAG_CALIBRATION_STATE_FAILED: return "failed";
    default: return "unknown";
  }
}

void PrintTagResult(const api::TagCalibration& t) {
  std::cout << "tag calibration " << t.calibration_id() << ": " << TagStateText(t.state()) << ", " << t.ranges()
            << " ranges from " << t.anchors_heard() << " anchors in " << FormatNumber(t.elapsed_s(), 1) << " s: " << t.message()
            << "\n";
  if (t.state() != api::TAG_CALIBRATION_STATE_DONE) return;
  std::vector<std::vector<std::string>> rows;
  for (const api::TagCalibrationAnchor& a : t.anchors()) {
    rows.push_back({a.anchor_id().empty() ? BoardIdText(a.device_id()) : a.anchor_id(), std::to_string(a.ranges()),
                    FormatNumber(a.distance_m(), 3), FormatNumber(a.residual_m() * 100, 1), FormatNumber(a.sigma_m() * 100, 1),
                    a.rejected() ? "rejected" : "-"});
  }
  PrintTable({"ANCHOR", "RANGES", "DISTANCE_M", "RESID_CM", "SIGMA_CM", "FLAGS"}, rows);
  std::cout << "  delay " << t.current_delay_ticks() << " -> " << t.proposed_delay_ticks() << " ticks (error "
            << FormatNumber(t.delay_error_ticks(), 1) << " +- " << FormatNumber(t.delay_sigma_ticks(), 1)
            << " ticks), chi-square " << FormatNumber(t.chi2(), 1) << " (limit " << FormatNumber(t.chi2_limit(), 1) << ")"
            << (t.inconsistent() ? ": FLAGGED, tag moved or wrong point" : "") << "\n";
  for (const std::string& p : t.problems()) std::cout << "  problem: " << p << "\n";
}

void AddCalibrateTagCommand(CLI::App* parent, int* exit_code) {
  auto args = std::make_shared<TagArgs>();
  CLI::App* cmd = parent->add_subcommand("tag", "Calibrate a tag's antenna delay at a surveyed point and accept it");
  AddApiFlags(cmd, &args->api);
  cmd->add_option("--tag", args->tag, "the tag's device id (0x hex or decimal)")->transform(BoardIdArg());
  cmd->add_option("--at", args->at, "the surveyed point X,Y,Z (m, site frame)")->delimiter(',')->expected(3);
  cmd->add_option("--duration", args->duration_s, "seconds of ranging to collect (default 10, at most 300)")
      ->check(CLI::Range(0.1, 300.0));
  cmd->add_option("--calibration", args->calibration, "show (and --accept) this calibration instead of starting one");
  cmd->add_flag("--accept", args->accept, "accept the result: store the delay and send it to the tag");
  cmd->add_flag("--force", args->force, "with --accept: also a result flagged inconsistent");
  cmd->add_option("--ack-timeout", args->ack_timeout_s, "seconds to wait for the tag's ack after --accept (0: no wait)");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->add_flag("--list", args->list, "list the kept tag calibrations, newest first (with --tag: of that tag only)");
  cmd->add_option("--limit", args->limit, "with --list: at most this many (1..50)")->check(CLI::Range(1, 50));
  cmd->callback([args, exit_code] {
    if (args->list) {
      auto c = ConnectClient(args->api, exit_code);
      if (!c) return;
      api::ListTagCalibrationsRequest req;
      req.set_limit(args->limit);
      req.set_device_id(args->tag);
      api::ListTagCalibrationsResponse res;
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate tag --list", c->calibration().ListTagCalibrations(ctx.get(), req, &res))) != 0)
        return;
      if (args->api.json) return PrintJson(res);
      std::vector<std::vector<std::string>> rows;
      for (const api::TagCalibration& t : res.calibrations()) {
        char point[96];
        std::snprintf(point, sizeof point, "%.3f,%.3f,%.3f", t.x_m(), t.y_m(), t.z_m());
        const bool done = t.state() == api::TAG_CALIBRATION_STATE_DONE;
        rows.push_back({std::to_string(t.calibration_id()), BoardIdText(t.device_id()), TagStateText(t.state()),
                        WallText(t.started_at_ms()), t.who(), point, std::to_string(t.current_delay_ticks()),
                        done ? std::to_string(t.proposed_delay_ticks()) : "-",
                        t.accepted() ? (t.acked() ? "acked" : "sent") : (done && t.inconsistent() ? "flagged" : "-"),
                        t.message()});
      }
      PrintTable({"ID", "TAG", "STATE", "STARTED_UTC", "WHO", "POINT_M", "DELAY", "PROPOSED", "ACCEPTED", "MESSAGE"}, rows);
      return;
    }
    if (args->calibration == 0 && (args->tag == 0 || args->at.size() != 3)) {
      std::cerr << "uwbctl: calibrate tag: --tag and --at X,Y,Z are required (or --calibration N)\n";
      *exit_code = 2;
      return;
    }
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::TagCalibration t;
    if (args->calibration == 0) {
      api::CalibrateTagRequest req;
      req.set_device_id(args->tag);
      req.set_x_m(args->at[0]);
      req.set_y_m(args->at[1]);
      req.set_z_m(args->at[2]);
      req.set_duration_s(args->duration_s);
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate tag", c->calibration().CalibrateTag(ctx.get(), req, &t))) != 0) return;
    }
    const uint32_t id = args->calibration != 0 ? args->calibration : t.calibration_id();
    for (;;) {
      api::GetTagCalibrationRequest g;
      g.set_calibration_id(id);
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate tag", c->calibration().GetTagCalibration(ctx.get(), g, &t))) != 0) return;
      if (t.state() != api::TAG_CALIBRATION_STATE_COLLECTING) break;
      if (!args->quiet && !args->api.json) {
        std::cerr << "tag calibration " << id << ": collecting, " << t.ranges() << " ranges from " << t.anchors_heard()
                  << " anchors, " << FormatNumber(t.elapsed_s(), 1) << " / " << FormatNumber(t.duration_s(), 1) << " s\n";
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    if (args->api.json && !args->accept) return PrintJson(t);
    if (!args->api.json) PrintTagResult(t);
    if (t.state() == api::TAG_CALIBRATION_STATE_FAILED) {
      std::cerr << "uwbctl: calibrate tag: calibration " << id << " failed: " << t.message() << "\n";
      *exit_code = kExitConflict;
      return;
    }
    if (!args->accept) return;
    api::AcceptTagCalibrationRequest a;
    a.set_calibration_id(id);
    a.set_force(args->force);
    {
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate tag --accept", c->calibration().AcceptTagCalibration(ctx.get(), a, &t))) != 0)
        return;
    }
    if (!args->api.json) {
      std::cout << "accepted: delay " << t.proposed_delay_ticks() << " ticks sent to the tag (BoardSettings "
                << t.settings_sequence() << ")\n";
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(int64_t(args->ack_timeout_s * 1000));
    while (!t.acked() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      api::GetTagCalibrationRequest g;
      g.set_calibration_id(id);
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate tag", c->calibration().GetTagCalibration(ctx.get(), g, &t))) != 0) return;
    }
    if (args->api.json) return PrintJson(t);
    if (t.acked()) {
      std::cout << "the tag acked BoardSettings " << t.settings_sequence() << ": it runs " << t.proposed_delay_ticks()
                << " ticks\n";
    } else if (args->ack_timeout_s > 0) {
      std::cerr << "uwbctl: calibrate tag: no ack from the tag within " << FormatNumber(args->ack_timeout_s, 1)
                << " s (it gets the settings again when its session starts)\n";
      *exit_code = kExitConflict;
    }
  });
}

// `calibrate list [--limit N]`: the kept runs, newest first; `calibrate show ID`: one run's table.
void AddCalibrateListCommands(CLI::App* parent, int* exit_code) {
  struct ListArgs {
    ApiCliOptions api;
    uint32_t limit = 20;
    uint32_t run = 0;
  };
  auto args = std::make_shared<ListArgs>();
  CLI::App* list = parent->add_subcommand("list", "List the calibration runs kept by uwbd (newest first, across restarts)");
  AddApiFlags(list, &args->api);
  list->add_option("--limit", args->limit, "at most this many runs (1..50)")->check(CLI::Range(1, 50));
  list->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::ListCalibrationRunsRequest req;
    req.set_limit(args->limit);
    api::ListCalibrationRunsResponse res;
    auto ctx = c->NewContext();
    if ((*exit_code = ReportStatus("calibrate list", c->calibration().ListCalibrationRuns(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const api::CalibrationRun& r : res.runs()) {
      int acceptable = 0, accepted = 0;
      for (const api::CalibrationAnchor& a : r.anchors()) {
        acceptable += a.acceptable();
        accepted += a.accepted();
      }
      rows.push_back({std::to_string(r.run_id()), StateText(r.state()), WallText(r.started_at_ms()), r.who(),
                      std::to_string(r.anchors_size()), std::to_string(acceptable), std::to_string(accepted),
                      r.accepted_revision() != 0 ? std::to_string(r.accepted_revision()) : "-", r.message()});
    }
    PrintTable({"RUN", "STATE", "STARTED_UTC", "WHO", "ANCHORS", "ACCEPTABLE", "ACCEPTED", "ACCEPTED_REV", "MESSAGE"}, rows);
  });
  auto show_args = std::make_shared<ListArgs>();
  CLI::App* show = parent->add_subcommand("show", "Show one calibration run (kept across restarts) by id");
  AddApiFlags(show, &show_args->api);
  show->add_option("run", show_args->run, "the run id")->required();
  show->callback([show_args, exit_code] {
    auto c = ConnectClient(show_args->api, exit_code);
    if (!c) return;
    api::GetCalibrationRequest g;
    g.set_run_id(show_args->run);
    api::CalibrationRun run;
    auto ctx = c->NewContext();
    if ((*exit_code = ReportStatus("calibrate show", c->calibration().GetCalibration(ctx.get(), g, &run))) != 0) return;
    if (show_args->api.json) return PrintJson(run);
    PrintResult(run);
    std::cout << "  started " << WallText(run.started_at_ms()) << " UTC by " << run.who() << ", finished "
              << WallText(run.finished_at_ms()) << (run.accepted_revision() != 0 ? ", accepted in revision " + std::to_string(run.accepted_revision()) : "")
              << "\n";
  });
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Run an anchor calibration (delays, self-survey) and accept it");
  AddApiFlags(cmd, &args->api);
  cmd->add_option("--run", args->run, "show (and --accept) this run instead of starting one");
  cmd->add_option("--rounds", args->rounds, "passes of every anchor over its peers (1..1000)")->check(CLI::Range(1, 1000));
  cmd->add_option("--anchor", args->anchors, "anchor id that initiates (repeat; default: all)");
  cmd->add_flag("--delays", args->delays, "solve antenna delays (the default when nothing is asked)");
  cmd->add_flag("--self-survey", args->self_survey, "solve anchor positions");
  cmd->add_option("--origin", args->origin, "self-survey: anchor at the origin");
  cmd->add_option("--plus-x", args->plus_x, "self-survey: anchor on +x");
  cmd->add_option("--plus-y", args->plus_y, "self-survey: anchor on the +y side");
  cmd->add_flag("--3d", args->three_d, "self-survey in 3-D (else the survey's heights)");
  cmd->add_flag("--align-to-survey", args->align,
                "self-survey: move the solution rigidly onto today's survey (proposals in the site's frame; "
                "anchors that do not fit get a displacement)");
  cmd->add_option("--run-timeout", args->timeout_s, "seconds before the run gives up (0: automatic)");
  cmd->add_flag("--accept", args->accept, "accept the result (every acceptable anchor)");
  cmd->add_option("--accept-anchor", args->accept_anchors, "accept only this anchor (repeat; implies --accept)");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  AddCalibrateTagCommand(cmd, exit_code);
  AddCalibrateListCommands(cmd, exit_code);
  cmd->callback([args, exit_code, cmd] {
    if (cmd->got_subcommand("tag") || cmd->got_subcommand("list") || cmd->got_subcommand("show")) return;  // ran their own
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::CalibrationRun run;
    if (args->run == 0) {
      api::StartCalibrationRequest req;
      req.set_rounds(args->rounds);
      for (const auto& a : args->anchors) req.add_anchors(a);
      req.set_delays(args->delays || !args->self_survey);
      req.set_self_survey(args->self_survey);
      req.set_origin(args->origin);
      req.set_plus_x(args->plus_x);
      req.set_plus_y(args->plus_y);
      req.set_three_d(args->three_d);
      req.set_align_to_survey(args->align);
      req.set_timeout_s(args->timeout_s);
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate", c->calibration().StartCalibration(ctx.get(), req, &run))) != 0) return;
    }
    const uint32_t id = args->run != 0 ? args->run : run.run_id();
    for (;;) {
      api::GetCalibrationRequest g;
      g.set_run_id(id);
      auto ctx = c->NewContext();
      if ((*exit_code = ReportStatus("calibrate", c->calibration().GetCalibration(ctx.get(), g, &run))) != 0) return;
      if (Finished(run)) break;
      if (!args->quiet && !args->api.json) {
        std::cerr << "run " << id << ": " << StateText(run.state()) << ", pairs " << run.pairs_heard() << "/"
                  << run.pairs_expected() << ", slots " << run.slots_done() << "/" << run.slots_per_initiator() << ", "
                  << FormatNumber(run.elapsed_s(), 1) << " s\n";
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    if (args->api.json) {
      PrintJson(run);
    } else {
      PrintResult(run);
    }
    if (run.state() == api::CALIBRATION_STATE_FAILED) {
      std::cerr << "uwbctl: calibrate: run " << id << " failed: " << run.message() << "\n";
      *exit_code = kExitConflict;
      return;
    }
    if (!args->accept && args->accept_anchors.empty()) return;
    api::AcceptCalibrationRequest a;
    a.set_run_id(id);
    for (const auto& x : args->accept_anchors) a.add_anchors(x);
    api::AcceptCalibrationResponse res;
    auto ctx = c->NewContext();
    if ((*exit_code = ReportStatus("calibrate --accept", c->calibration().AcceptCalibration(ctx.get(), a, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::cout << "accepted";
    for (const auto& x : res.accepted()) std::cout << " " << x;
    std::cout << ": config revision " << res.config_revision() << " (the boards ack it as usual: uwbctl config status)\n";
  });
}

}  // namespace uwb
