#include "sdk/uwbctl/accuracy_command.h"

#include <cstdio>
#include <memory>
#include <string>

#include "sdk/uwbctl/replay/accuracy.h"
#include "sdk/uwbctl/replay_command.h"

namespace uwb {
namespace {

struct AccuracyArgs {
  AccuracyOptions options;
  bool json = false;
};

void PrintStatsJson(const char* name, const ErrorStats& s, bool last) {
  std::printf("\"%s\":{\"count\":%llu,\"mean_m\":%.4f,\"rms_m\":%.4f,\"median_m\":%.4f,\"p95_m\":%.4f,\"max_m\":%.4f}%s",
              name, static_cast<unsigned long long>(s.count), s.mean_m, s.rms_m, s.median_m, s.p95_m, s.max_m,
              last ? "" : ",");
}

void PrintRow(const std::string& tag, const TagAccuracy& a) {
  std::printf("%-12s %8llu %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f\n", tag.c_str(),
              static_cast<unsigned long long>(a.horizontal.count), a.horizontal.mean_m, a.horizontal.median_m,
              a.horizontal.p95_m, a.horizontal.max_m, a.spatial.mean_m, a.spatial.p95_m);
}

int Run(const AccuracyArgs& args) {
  AccuracyReport report;
  std::string error;
  if (!ComputeAccuracy(args.options, &report, &error)) {
    std::fprintf(stderr, "uwbctl accuracy: %s\n", error.c_str());
    return kExitBadInput;
  }
  if (args.json) {
    std::printf("{\"tags\":{");
    size_t i = 0;
    for (const auto& [tag, a] : report.tags) {
      std::printf("\"%s\":{", tag.c_str());
      PrintStatsJson("horizontal", a.horizontal, false);
      PrintStatsJson("spatial", a.spatial, false);
      std::printf("\"unscored\":%llu}%s", static_cast<unsigned long long>(a.unscored),
                  ++i == report.tags.size() ? "" : ",");
    }
    std::printf("},\"all\":{");
    PrintStatsJson("horizontal", report.all.horizontal, false);
    PrintStatsJson("spatial", report.all.spatial, false);
    std::printf("\"unscored\":%llu}}\n", static_cast<unsigned long long>(report.all.unscored));
    return kExitOk;
  }
  std::printf("%-12s %8s %8s %8s %8s %8s %8s %8s\n", "tag", "fixes", "2d_mean", "2d_med", "2d_p95", "2d_max",
              "3d_mean", "3d_p95");
  for (const auto& [tag, a] : report.tags) PrintRow(tag, a);
  if (report.tags.size() > 1) PrintRow("(all)", report.all);
  std::printf("errors in metres; %llu estimates outside the truth's time span were not scored\n",
              static_cast<unsigned long long>(report.all.unscored));
  return kExitOk;
}

}  // namespace

void AddAccuracyCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<AccuracyArgs>();
  CLI::App* cmd = app.add_subcommand("accuracy", "Compare estimated positions with ground truth");
  cmd->add_option("--positions", args->options.positions_path, "POSITIONS.csv (t_ns,tag,x,y,z,...)")->required();
  cmd->add_option("--truth", args->options.truth_path, "TRUTH.csv (t_ns,tag,x,y,z)")->required();
  cmd->add_option("--skip", args->options.skip_s, "Do not score the first S seconds of each tag (convergence)");
  cmd->add_flag("--json", args->json, "Print JSON instead of a table");
  cmd->callback([args, exit_code] { *exit_code = Run(*args); });
}

}  // namespace uwb
