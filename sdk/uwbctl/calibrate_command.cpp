// `uwbctl calibrate`: start a calibration run (issue 13), watch its progress, print the result
// table, and with --accept accept it (all acceptable anchors, or --accept-anchor ID ...).
// `uwbctl calibrate --run N` shows (and with --accept accepts) an existing run instead of starting
// one. Exit codes as every API subcommand (api_cli.h); a run that FAILED exits kExitConflict (7)
// with its message; --accept with anchors that are not acceptable exits 2 naming them.
#include <chrono>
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
  cmd->callback([args, exit_code] {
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
