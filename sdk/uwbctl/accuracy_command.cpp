#include "sdk/uwbctl/accuracy_command.h"

#include <cstdio>
#include <memory>
#include <string>

#include "sdk/uwbctl/replay/accuracy.h"
#include "sdk/uwbctl/replay/static_points.h"
#include "sdk/uwbctl/replay_command.h"
#include "sdk/uwbctl/report/accuracy_report.h"

namespace uwb {
namespace {

struct AccuracyArgs {
  AccuracyOptions options;
  DwellOptions dwell;
  std::string anchors_path;
  std::string report_dir;
  size_t ellipse_every = 0;
  bool json = false;
};

void PrintRow(const std::string& tag, const TagAccuracy& a) {
  std::printf("%-12s %8llu %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f\n", tag.c_str(),
              static_cast<unsigned long long>(a.horizontal.count), a.horizontal.rms_m, a.horizontal.mean_m,
              a.horizontal.median_m, a.horizontal.p95_m, a.horizontal.max_m, a.spatial.mean_m, a.spatial.p95_m);
}

int Run(const AccuracyArgs& args) {
  Result<AccuracyReportData> data = LoadAccuracyReportData(args.options, args.anchors_path, args.dwell);
  if (!data.ok()) {
    std::fprintf(stderr, "uwbctl accuracy: %s\n", data.status().message());
    return kExitBadInput;
  }
  data->ellipse_every = args.ellipse_every;
  if (!args.report_dir.empty()) {
    if (const Status st = WriteAccuracyReport(args.report_dir, *data); !st.ok()) {
      std::fprintf(stderr, "uwbctl accuracy: %s\n", st.message());
      return kExitOutput;
    }
  }
  if (args.json) {
    std::fputs(RenderAccuracyJson(*data).c_str(), stdout);
    return kExitOk;
  }
  const AccuracyReport& report = data->accuracy;
  std::printf("%-12s %8s %8s %8s %8s %8s %8s %8s %8s\n", "tag", "fixes", "2d_rmse", "2d_mean", "2d_med", "2d_p95",
              "2d_max", "3d_mean", "3d_p95");
  for (const auto& [tag, a] : report.tags) PrintRow(tag, a);
  if (report.tags.size() > 1) PrintRow("(all)", report.all);
  std::printf("errors in metres; %llu estimates outside the truth's time span were not scored\n",
              static_cast<unsigned long long>(report.all.unscored));
  if (!data->points.empty()) {
    const StaticPointsSummary s = SummarisePoints(data->points);
    std::printf("static points: %zu (scored %.1f s after each arrival); mean 2-D error per point: average %.1f cm, "
                "worst %.1f cm; worst sigma %.1f cm\n",
                s.points, args.dwell.settle_s, s.mean_of_means_m * 100, s.max_mean_m * 100, s.max_sigma_m * 100);
  }
  if (!args.report_dir.empty()) std::printf("report: %s/index.html\n", args.report_dir.c_str());
  return kExitOk;
}

}  // namespace

void AddAccuracyCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<AccuracyArgs>();
  CLI::App* cmd = app.add_subcommand("accuracy", "Compare estimated positions with ground truth");
  cmd->add_option("--positions", args->options.positions_path, "POSITIONS.csv (t_ns,tag,x,y,z,...)")->required();
  cmd->add_option("--truth", args->options.truth_path, "TRUTH.csv (t_ns,tag,x,y,z)")->required();
  cmd->add_option("--skip", args->options.skip_s, "Do not score the first S seconds of each tag (convergence)");
  cmd->add_flag("--json", args->json, "Print JSON (the accuracy.json format) instead of a table");
  cmd->add_option("--report", args->report_dir, "Write DIR/index.html (figures) and DIR/accuracy.json");
  cmd->add_option("--anchors", args->anchors_path, "ANCHORS.csv to draw on the report's site plan");
  cmd->add_option("--settle", args->dwell.settle_s, "Static points: seconds not scored after each arrival (2)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--dwell-min", args->dwell.min_dwell_s, "Static points: truth at rest this long is a point (5 s)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--ellipse-every", args->ellipse_every, "Report: draw the 3-sigma ellipse of every N-th fix "
                  "(default: about 40 per tag)");
  cmd->callback([args, exit_code] { *exit_code = Run(*args); });
}

}  // namespace uwb
