#include "sdk/uwbctl/replay_command.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sdk/uwbctl/replay/filter_toml.h"
#include "sdk/uwbctl/replay/replay.h"

namespace uwb {
namespace {

struct ReplayArgs {
  std::string anchors;
  std::string ranges;
  std::string out;
  std::string filter;
  double fixed_height_m = 0;
  bool skip_bad = false;
  bool quiet = false;
  std::string estimator = "window";
  bool smooth = false;
  std::string bounds;
  CLI::Option* fixed_height = nullptr;
};

// "x0,y0,x1,y1" (a box) or "x,y;x,y;x,y[;...]" (a floor polygon, 3..16 vertices), metres.
bool ParseBounds(const std::string& text, SiteBounds* out, std::string* error) {
  std::vector<double> v;
  std::string token;
  const bool polygon = text.find(';') != std::string::npos;
  for (size_t i = 0; i <= text.size(); ++i) {
    const char c = i < text.size() ? text[i] : ';';
    if (c == ',' || c == ';') {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end);
      if (token.empty() || end == nullptr || *end != '\0' || !std::isfinite(x)) {
        *error = "--bounds: '" + token + "' is not a number (want x0,y0,x1,y1 or x,y;x,y;x,y...)";
        return false;
      }
      v.push_back(x);
      token.clear();
    } else if (c != ' ') {
      token += c;
    }
  }
  SiteBounds b;
  if (!polygon) {
    if (v.size() != 4) {
      *error = "--bounds: a box is x0,y0,x1,y1 (4 numbers), got " + std::to_string(v.size());
      return false;
    }
    b = SiteBounds::Box(Scalar(std::min(v[0], v[2])), Scalar(std::min(v[1], v[3])), Scalar(std::max(v[0], v[2])),
                        Scalar(std::max(v[1], v[3])));
  } else {
    if (v.size() % 2 != 0 || v.size() / 2 < 3 || v.size() / 2 > kMaxBoundsVertices) {
      *error = "--bounds: a polygon is 3 to 16 vertices x,y separated by ';'";
      return false;
    }
    for (size_t i = 0; i < v.size(); i += 2) b.vertices[b.vertex_count++] = Vector2(Scalar(v[i]), Scalar(v[i + 1]));
  }
  if (const Status st = b.Validate(); !st.ok()) {
    *error = std::string("--bounds: ") + st.message();
    return false;
  }
  *out = b;
  return true;
}

void PrintProgress(const ReplayProgress& p, bool tty) {
  const double pct = p.bytes_total ? 100.0 * double(p.bytes_done) / double(p.bytes_total) : 100.0;
  const double rate = p.elapsed_s > 0 ? double(p.rows) / p.elapsed_s : 0.0;
  std::fprintf(stderr, "%sreplay: %5.1f%%  %llu rows  %.3g rows/s%s", tty ? "\r" : "", pct,
               static_cast<unsigned long long>(p.rows), rate, tty ? "" : "\n");
  std::fflush(stderr);
}

int RunReplayCommand(const ReplayArgs& args) {
  ReplayOptions options;
  options.anchors_path = args.anchors;
  options.ranges_path = args.ranges;
  options.out_path = args.out;
  options.skip_bad = args.skip_bad;
  if (args.estimator == "window") {
    options.estimator = ReplayEstimator::kWindow;
  } else if (args.estimator == "ekf") {
    options.estimator = ReplayEstimator::kEkf;
  } else {
    std::fprintf(stderr, "uwbctl replay: --estimator must be 'ekf' or 'window', got '%s'\n", args.estimator.c_str());
    return kExitUsage;
  }
  if (args.smooth && options.estimator != ReplayEstimator::kWindow) {
    std::fprintf(stderr, "uwbctl replay: --smooth needs --estimator window\n");
    return kExitUsage;
  }
  options.smooth = args.smooth;
  if (!args.bounds.empty()) {
    std::string error;
    if (!ParseBounds(args.bounds, &options.bounds, &error)) {
      std::fprintf(stderr, "uwbctl replay: %s\n", error.c_str());
      return kExitUsage;
    }
  }
  if (!args.filter.empty()) {
    std::string error;
    if (!LoadFilterToml(args.filter, &options.filter, &error)) {
      std::fprintf(stderr, "uwbctl replay: %s\n", error.c_str());
      return kExitBadInput;
    }
  }
  if (args.fixed_height->count() > 0) {
    if (!std::isfinite(args.fixed_height_m)) {
      std::fprintf(stderr, "uwbctl replay: --fixed-height must be a finite height in metres\n");
      return kExitUsage;
    }
    options.fixed_height_m = args.fixed_height_m;
  }
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  bool progress_shown = false;
  if (!args.quiet) {
    options.progress_interval_s = tty ? 0.5 : 5.0;
    options.progress = [tty, &progress_shown](const ReplayProgress& p) {
      PrintProgress(p, tty);
      progress_shown = true;
    };
  }

  const ReplayResult result = RunReplay(options);
  if (progress_shown && tty) std::fputc('\n', stderr);
  const ReplayStats& s = result.stats;
  if (s.bad_rows_total > 0) {
    std::fprintf(stderr, "uwbctl replay: skipped %llu bad rows:", static_cast<unsigned long long>(s.bad_rows_total));
    for (size_t k = 0; k < kBadRowKinds; ++k) {
      if (s.bad_rows[k]) {
        std::fprintf(stderr, " %s=%llu", BadRowName(static_cast<BadRow>(k)),
                     static_cast<unsigned long long>(s.bad_rows[k]));
      }
    }
    std::fputc('\n', stderr);
    for (size_t k = 0; k < kBadRowKinds; ++k) {
      if (s.bad_rows[k]) std::fprintf(stderr, "uwbctl replay:   first %s: %s\n", BadRowName(static_cast<BadRow>(k)), s.first_bad_row[k].c_str());
    }
  }
  if (result.outcome != ReplayOutcome::kOk) {
    std::fprintf(stderr, "uwbctl replay: %s\n", result.error.c_str());
    return result.outcome == ReplayOutcome::kOutputError ? kExitOutput : kExitBadInput;
  }
  if (!args.quiet) {
    const double rate = s.seconds > 0 ? double(s.rows) / s.seconds : 0.0;
    std::fprintf(stderr,
                 "uwbctl replay: %llu rows (%llu used, %llu bad), %llu tags, %llu epochs, %llu fixes, "
                 "%llu fused (%llu down-weighted), %llu rejected (gate %.2f %%), %.3f s, %.3g rows/s\n",
                 static_cast<unsigned long long>(s.rows), static_cast<unsigned long long>(s.rows_used),
                 static_cast<unsigned long long>(s.bad_rows_total), static_cast<unsigned long long>(s.tags),
                 static_cast<unsigned long long>(s.epochs), static_cast<unsigned long long>(s.fixes),
                 static_cast<unsigned long long>(s.measurements.fused),
                 static_cast<unsigned long long>(s.measurements.downweighted),
                 static_cast<unsigned long long>(s.measurements.rejected_gate + s.measurements.rejected_nlos +
                                                 s.measurements.rejected_implausible +
                                                 s.measurements.rejected_stale),
                 100.0 * s.measurements.gate_rejected_share(), s.seconds, rate);
  }
  return kExitOk;
}

}  // namespace

void AddReplayCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand("replay", "Run a recorded range log through an estimator (window or the tag's EKF)");
  cmd->add_option("--anchors", args->anchors, "ANCHORS.csv: id,x,y,z[,range_bias_m] (metres)")->required();
  cmd->add_option("--ranges", args->ranges, "RANGES.csv: t_ns,tag,anchor,range_m[,rx_dbm,fp_dbm]")->required();
  cmd->add_option("--out", args->out, "POSITIONS.csv to write (see docs/formats.md)")->required();
  args->fixed_height = cmd->add_option("--fixed-height", args->fixed_height_m,
                                       "Estimate x,y only, with the tag at this height Z (metres)");
  cmd->add_option("--filter", args->filter, "FILE.toml with FilterSettings keys");
  cmd->add_option("--estimator", args->estimator,
                  "window (default: the gateway's sliding-window robust estimator) or ekf (the tag's tracker)");
  cmd->add_option("--bounds", args->bounds,
                  "Site bounds: a floor box x0,y0,x1,y1 or polygon x,y;x,y;x,y... (metres); fixes outside are refused");
  cmd->add_flag("--smooth", args->smooth,
                "Offline: each row smoothed with the window's later ranges (fixed lag = window; --estimator window)");
  cmd->add_flag("--skip-bad", args->skip_bad, "Skip bad rows (count them by reason) instead of stopping");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress or summary on stderr");
  cmd->callback([args, exit_code] { *exit_code = RunReplayCommand(*args); });
}

}  // namespace uwb
