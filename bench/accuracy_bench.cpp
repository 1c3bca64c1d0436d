// accuracy_bench: positioning accuracy of every estimator on every simulator scenario and several
// seeds, run causally and UWB-only (bench/README.md "accuracy_bench"). Prints a table and the issue
// 11 targets beside the measured numbers; asserts nothing (exit code 0 unless a run fails).
//   accuracy_bench [--scenarios a,b] [--seeds N] [--duration S] [--keep DIR] [--skip S]
//                  [--no-diagnostics] [--fixed-height a,b] [--breakdown] [--uwbsim PATH]
//                  [--scenario-dir DIR]
#include <CLI/CLI.hpp>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bench/accuracy_breakdown.h"
#include "bench/accuracy_estimators.h"
#include "firmware/sim/scenario.h"
#include "bench/sim_runner.h"
#include "sdk/csv/csv_writer.h"
#include "sdk/uwbctl/replay/accuracy.h"
#include "sdk/uwbctl/replay/static_points.h"
#include "sdk/uwbctl/report/accuracy_report.h"

namespace uwb::bench {
namespace {

namespace fs = std::filesystem;

struct ScenarioSpec {
  const char* name;
  double duration_s;   // default simulated seconds per seed
  bool fixed_height;   // 2-D at the truth's median height
  bool ranges_only;    // the conditions it models have no rx/fp diagnostics
};

// Defaults chosen so the whole bench (6 scenarios x 3 seeds) runs in a few minutes.
constexpr ScenarioSpec kScenarios[] = {
    {"paper-room", 60, false, false},  {"paper-grid", 360, false, false}, {"warehouse", 60, false, false},
    {"behind-walls", 300, true, true}, {"corridor", 120, true, true},     {"biased-fast", 60, false, false},
};

constexpr Estimator kEstimators[] = {Estimator::kEkf, Estimator::kLegacy, Estimator::kLeastSquares,
                                     Estimator::kWindow};
// The estimators the targets are about (the new ones), compared with the baselines.
constexpr Estimator kCandidates[] = {Estimator::kEkf, Estimator::kWindow};

// Issue 11 targets.
constexpr double kBehindWallsRmseM = 0.30, kBehindWallsP95M = 0.6, kBehindWallsVsLegacy = 0.5;
constexpr double kPaperRoomRmseM = 0.04;
constexpr double kGridMeanM = 0.05, kGridSigmaM = 0.03;
constexpr double kWarehouseToleranceM = 0.01;  // "worse": RMSE above legacy's by more than this
constexpr uint64_t kWarehouseTrackedFixes = 10;  // a tag legacy tracks: at least this many scored fixes
// Anchors whose heights span less than this cannot resolve z: uwbsim then configures its tags in
// fixed-height mode at the tag's height (firmware/sim/uwbsim/sim_site.cpp), and so does the bench.
constexpr double kCoplanarAnchorsM = 1.0;

struct Options {
  std::vector<std::string> scenarios;
  int seeds = 3;
  double duration_s = 0;
  std::string keep_dir;
  double skip_s = 0;
  bool no_diagnostics = false;
  std::vector<std::string> fixed_height;
  bool fixed_height_given = false;
  bool bounds = true;  // give the trackers the scenario's floor box as site bounds
  bool breakdown = false;  // print where the candidates' error comes from (accuracy_breakdown.h)
  std::string uwbsim;
  std::string scenario_dir = UWB_SCENARIO_DIR;
};

struct RunResult {  // one (seed, estimator)
  int seed = 0;
  AccuracyReport report;
  EstimatorRun run;
  StaticPointsSummary points;
  size_t points_passing = 0;
  bool has_points = false;
};

struct Pooled {
  ErrorStats stats;
  uint64_t fixes = 0, epochs = 0, ranges = 0, gate_rejected = 0;
};

std::string Percent(uint64_t part, uint64_t whole) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f%%", whole ? 100.0 * double(part) / double(whole) : 0.0);
  return buf;
}

void PrintRow(const std::string& scenario, const std::string& seed, Estimator e, uint64_t fixes, uint64_t epochs,
              const ErrorStats& s, uint64_t gate, uint64_t ranges) {
  std::printf("%-13s %5s %-8s %7llu %7llu %8.3f %8.3f %8.3f %8s\n", scenario.c_str(), seed.c_str(), EstimatorName(e),
              static_cast<unsigned long long>(fixes), static_cast<unsigned long long>(epochs), s.rms_m, s.p95_m,
              s.max_m, Percent(gate, ranges).c_str());
  std::fflush(stdout);
}

const char* Verdict(bool ok) { return ok ? "PASS" : "FAIL"; }

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

Status WritePositions(const std::string& path, const Tracks& tracks) {
  CsvWriter w;
  if (!w.Open(path)) return Status(StatusCode::kInvalidArgument, w.error().ToString());
  for (const char* h : {"t_ns", "tag", "x", "y", "z", "cov_xx", "cov_xy", "cov_yy"}) w.Text(h);
  w.EndRow();
  for (const auto& [tag, points] : tracks) {
    for (const TrackPoint& p : points) {
      w.Int(p.t_ns);
      w.Text(tag);
      w.Fixed(p.x, 4);
      w.Fixed(p.y, 4);
      w.Fixed(p.z, 4);
      w.General(p.cov_xx, 5);
      w.General(p.cov_xy, 5);
      w.General(p.cov_yy, 5);
      w.EndRow();
    }
  }
  if (!w.Close()) return Status(StatusCode::kInvalidArgument, w.error().ToString());
  return Status::Ok();
}

class Bench {
 public:
  explicit Bench(const Options& o) : o_(o) {}
  int Run();

 private:
  bool RunScenario(const ScenarioSpec& spec);
  void PrintTargets(const ScenarioSpec& spec, const std::map<Estimator, std::vector<RunResult>>& results,
                    const std::map<Estimator, Pooled>& pooled);

  const Options& o_;
  std::string work_;
  UwbsimInfo sim_;
  int failures_ = 0;
};

int Bench::Run() {
  if (!o_.keep_dir.empty()) {
    work_ = o_.keep_dir;
    std::error_code ec;
    fs::create_directories(work_, ec);
    if (ec) {
      std::fprintf(stderr, "accuracy_bench: %s: %s\n", work_.c_str(), ec.message().c_str());
      return 2;
    }
  } else {
    std::string tmpl = (fs::temp_directory_path() / "uwb-accuracy-bench-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) {
      std::perror("accuracy_bench: mkdtemp");
      return 2;
    }
    work_ = tmpl;
  }
  Result<UwbsimInfo> sim = ProbeUwbsim(o_.uwbsim, work_);
  if (!sim.ok()) {
    std::fprintf(stderr, "accuracy_bench: %s\n", sim.status().message());
    return 2;
  }
  sim_ = *sim;
  std::printf("accuracy_bench: uwbsim %s, seeds 1..%d (%s); estimators run causally, UWB-only, default "
              "FilterSettings; errors are 2-D, metres; gate_rej = ranges rejected by the innovation gate\n",
              sim_.path.c_str(), o_.seeds,
              sim_.has_seed_option ? "uwbsim --seed" : "[sim] seed set in a copy of the scenario");
  std::printf("%-13s %5s %-8s %7s %7s %8s %8s %8s %8s\n", "scenario", "seed", "estim.", "fixes", "epochs", "rmse_m",
              "p95_m", "max_m", "gate_rej");
  for (const std::string& name : o_.scenarios) {
    const ScenarioSpec* spec = nullptr;
    for (const ScenarioSpec& s : kScenarios) spec = name == s.name ? &s : spec;
    ScenarioSpec custom{name.c_str(), 60, false, false};
    if (spec == nullptr) spec = &custom;  // a scenario file the bench has no defaults for
    if (!fs::exists(fs::path(o_.scenario_dir) / (name + ".toml"))) {
      std::printf("%-13s skipped: %s/%s.toml does not exist\n", name.c_str(), o_.scenario_dir.c_str(), name.c_str());
      continue;
    }
    if (!RunScenario(*spec)) ++failures_;
  }
  if (o_.keep_dir.empty()) {
    std::error_code ec;
    fs::remove_all(work_, ec);
  } else {
    std::printf("kept: %s (per run: uwbsim output, positions-<estimator>.csv, report-<estimator>/index.html)\n",
                work_.c_str());
  }
  return failures_ ? 1 : 0;
}

bool Bench::RunScenario(const ScenarioSpec& spec_in) {
  ScenarioSpec spec = spec_in;
  if (o_.fixed_height_given) {
    spec.fixed_height = std::find(o_.fixed_height.begin(), o_.fixed_height.end(), spec.name) != o_.fixed_height.end();
  }
  const std::string name = spec.name;
  const double duration = o_.duration_s > 0 ? o_.duration_s : spec.duration_s;
  const bool ranges_only = spec.ranges_only || o_.no_diagnostics;
  const std::string scenario_path = (fs::path(o_.scenario_dir) / (name + ".toml")).string();
  std::map<Estimator, std::vector<RunResult>> results;
  std::map<Estimator, std::vector<double>> pooled_errors;
  std::map<Estimator, Pooled> pooled;
  std::map<Estimator, ErrorBreakdown> breakdown;
  std::string mode_note;
  for (int seed = 1; seed <= o_.seeds; ++seed) {
    const std::string dir = (fs::path(work_) / name / ("seed-" + std::to_string(seed))).string();
    std::fprintf(stderr, "accuracy_bench: %s seed %d: uwbsim %.0f s ...\n", name.c_str(), seed, duration);
    if (const Status st = RunUwbsim(sim_, scenario_path, uint64_t(seed), duration, dir); !st.ok()) {
      std::printf("%-13s %5d FAILED: %s\n", name.c_str(), seed, st.message());
      return false;
    }
    Result<RangeLog> log = LoadRangeLog(dir + "/anchors.csv", dir + "/ranges.csv", ranges_only);
    Result<Tracks> truth = ReadTrackCsv(dir + "/truth.csv");
    if (!log.ok() || !truth.ok()) {
      std::printf("%-13s %5d FAILED: %s\n", name.c_str(), seed,
                  (!log.ok() ? log.status() : truth.status()).message());
      return false;
    }
    EstimatorSettings settings;
    // The site's floor as a user would enter it: the scenario's [site] floor polygon, else a box
    // from its [site] size_m.
    if (const sim::ScenarioOrError sc = sim::LoadScenario(scenario_path); sc.ok() && o_.bounds) {
      const sim::Scenario& scenario = sc.scenario();
      settings.bounds = SiteBounds::Box(0, 0, Scalar(scenario.size_m.x()), Scalar(scenario.size_m.y()));
      if (scenario.floor.size() >= 3 && scenario.floor.size() <= kMaxBoundsVertices) {
        SiteBounds polygon;
        for (const Eigen::Vector2d& v : scenario.floor) polygon.vertices[polygon.vertex_count++] = v.cast<Scalar>();
        if (polygon.Validate().ok()) settings.bounds = polygon;
      }
    }
    double z_lo = 1e300, z_hi = -1e300;
    for (size_t i = 0; i < log->anchors.table.size(); ++i) {
      z_lo = std::min(z_lo, double(log->anchors.table.at(uint16_t(i)).position.z()));
      z_hi = std::max(z_hi, double(log->anchors.table.at(uint16_t(i)).position.z()));
    }
    const bool coplanar = z_hi - z_lo < kCoplanarAnchorsM;
    if (spec.fixed_height || coplanar) {
      std::set<std::string> heights;
      double h_lo = 1e300, h_hi = -1e300, varies = 0;
      for (const auto& [tag, rows] : *truth) {
        std::vector<double> z;
        double lo = 1e300, hi = -1e300;
        for (const TrackPoint& p : rows) {
          z.push_back(p.z);
          lo = std::min(lo, p.z);
          hi = std::max(hi, p.z);
        }
        const double h = Median(z);
        settings.fixed_height_m[tag] = h;
        h_lo = std::min(h_lo, h);
        h_hi = std::max(h_hi, h);
        varies = std::max(varies, hi - lo);
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.2f m", h);
        heights.insert(buf);
      }
      std::string list;
      if (heights.size() <= 3) {
        for (const std::string& h : heights) list += (list.empty() ? "" : ", ") + h;
      } else {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.2f-%.2f m over %zu tags", h_lo, h_hi, truth->size());
        list = buf;
      }
      if (varies > 0.05) {
        char buf[80];
        std::snprintf(buf, sizeof buf, " (truth z of a tag varies by up to %.2f m)", varies);
        list += buf;
      }
      mode_note = std::string(coplanar && !spec.fixed_height ? "anchors nearly coplanar, so (as uwbsim's tags) "
                                                             : "") +
                  "fixed height at the truth's median height per tag: " + list;
    } else {
      mode_note = "3-D";
    }
    std::fprintf(stderr, "accuracy_bench: %s seed %d: %llu ranges, %zu tags; estimating ...\n", name.c_str(), seed,
                 static_cast<unsigned long long>(log->rows), log->tags.size());
    for (Estimator e : kEstimators) {
      if (!EstimatorAvailable(e)) continue;
      RunResult r;
      r.seed = seed;
      r.run = RunEstimator(e, *log, settings);
      r.report = ScoreTracks(r.run.tracks, *truth, o_.skip_s);
      const std::vector<PointAccuracy> points =
          name == "paper-grid" ? ScoreStaticPoints(r.report, *truth, DwellOptions{}) : std::vector<PointAccuracy>{};
      if (!points.empty()) {
        r.has_points = true;
        r.points = SummarisePoints(points);
        for (const PointAccuracy& p : points) {
          r.points_passing += p.horizontal.count > 0 && p.horizontal.mean_m <= kGridMeanM && p.sigma_2d_m <= kGridSigmaM;
        }
      }
      PrintRow(name, std::to_string(seed), e, r.report.all.horizontal.count, r.run.epochs, r.report.all.horizontal,
               r.run.gate_rejected, r.run.ranges);
      for (const auto& [tag, acc] : r.report.tags) {
        for (const ScoredFix& f : acc.fixes) pooled_errors[e].push_back(f.error_2d_m);
      }
      Pooled& p = pooled[e];
      p.fixes += r.report.all.horizontal.count;
      p.epochs += r.run.epochs;
      p.ranges += r.run.ranges;
      p.gate_rejected += r.run.gate_rejected;
      if (!o_.keep_dir.empty()) {
        const std::string csv = dir + "/positions-" + EstimatorName(e) + ".csv";
        AccuracyReportData data;
        data.title = name + " seed " + std::to_string(seed) + ": " + EstimatorName(e);
        data.positions_path = csv;
        data.truth_path = dir + "/truth.csv";
        data.anchors_path = dir + "/anchors.csv";
        data.skip_s = o_.skip_s;
        data.accuracy = r.report;
        data.truth = *truth;
        for (size_t i = 0; i < log->anchors.ids.size(); ++i) {
          const Vector3& a = log->anchors.table.at(uint16_t(i)).position;
          data.anchors.push_back({log->anchors.ids[i], double(a.x()), double(a.y()), double(a.z())});
        }
        data.points = points;
        Status st = WritePositions(csv, r.run.tracks);
        if (st.ok()) st = WriteAccuracyReport(dir + "/report-" + EstimatorName(e), data);
        if (!st.ok()) std::fprintf(stderr, "accuracy_bench: --keep: %s\n", st.message());
      }
      if (o_.breakdown) breakdown[e].Merge(BreakDownErrors(r.report, *log, *truth));
      // Free the per-fix data; the summaries stay.
      for (auto& [tag, acc] : r.report.tags) acc.fixes = {};
      r.run.tracks = {};
      results[e].push_back(std::move(r));
    }
  }
  for (Estimator e : kEstimators) {
    if (!pooled.count(e)) continue;
    Pooled& p = pooled[e];
    p.stats = SummariseErrors(&pooled_errors[e]);
    PrintRow(name, "all", e, p.fixes, p.epochs, p.stats, p.gate_rejected, p.ranges);
  }
  std::printf("  %s: %.0f s per seed, %s, %s\n", name.c_str(), duration, mode_note.c_str(),
              ranges_only ? "ranges only (rx/fp power ignored)" : "with rx/fp power where the log has it");
  if (o_.breakdown) {
    for (Estimator c : kCandidates) {
      if (!breakdown.count(c)) continue;
      std::printf("  breakdown %s %s, all seeds (anchors heard in the second before the fix; truth still or "
                  "moving):\n%s", name.c_str(), EstimatorName(c), FormatBreakdown(breakdown[c], "    ").c_str());
    }
  }
  PrintTargets(spec, results, pooled);
  return true;
}

void Bench::PrintTargets(const ScenarioSpec& spec, const std::map<Estimator, std::vector<RunResult>>& results,
                         const std::map<Estimator, Pooled>& pooled) {
  const std::string name = spec.name;
  const auto stats = [&](Estimator e) { return pooled.at(e).stats; };
  for (Estimator c : kCandidates) {
    if (!pooled.count(c)) continue;
    const char* cn = EstimatorName(c);
    const ErrorStats s = stats(c);
    if (name == "behind-walls" && pooled.count(Estimator::kLegacy)) {
      const double legacy = stats(Estimator::kLegacy).rms_m;
      const bool ok = s.rms_m <= kBehindWallsRmseM && s.rms_m <= kBehindWallsVsLegacy * legacy && s.p95_m <= kBehindWallsP95M;
      std::printf("  target %s %s: RMSE <= %.2f m and <= %.1f x legacy (%.3f m), p95 <= %.1f m: RMSE %.3f, p95 %.3f "
                  "-> %s\n", name.c_str(), cn, kBehindWallsRmseM, kBehindWallsVsLegacy, kBehindWallsVsLegacy * legacy,
                  kBehindWallsP95M, s.rms_m, s.p95_m, Verdict(ok));
    } else if (name == "paper-room") {
      std::printf("  target %s %s: LOS RMSE <= %.2f m: %.3f -> %s\n", name.c_str(), cn, kPaperRoomRmseM, s.rms_m,
                  Verdict(s.rms_m <= kPaperRoomRmseM));
    } else if (name == "biased-fast" && pooled.count(Estimator::kLeastSquares)) {
      const double ls = stats(Estimator::kLeastSquares).rms_m;
      std::printf("  target %s %s: RMSE below per-epoch least squares (ls %.3f m): %.3f -> %s\n", name.c_str(), cn, ls,
                  s.rms_m, Verdict(s.rms_m < ls));
    } else if (name == "warehouse" && results.count(Estimator::kLegacy)) {
      // Per seed and tag: tags legacy tracks today must not get worse.
      size_t tracked = 0, worse = 0;
      std::string worst;
      double worst_delta = -1e300;
      const auto& mine = results.at(c);
      const auto& base = results.at(Estimator::kLegacy);
      for (size_t k = 0; k < base.size() && k < mine.size(); ++k) {
        for (const auto& [tag, b] : base[k].report.tags) {
          if (b.horizontal.count < kWarehouseTrackedFixes) continue;
          ++tracked;
          const auto it = mine[k].report.tags.find(tag);
          const bool lost = it == mine[k].report.tags.end() || it->second.horizontal.count == 0;
          const double delta = lost ? 1e300 : it->second.horizontal.rms_m - b.horizontal.rms_m;
          worse += delta > kWarehouseToleranceM;
          if (delta > worst_delta) {
            worst_delta = delta;
            char buf[160];
            if (lost) {
              std::snprintf(buf, sizeof buf, "tag %s seed %d: no fix vs legacy %.3f m", tag.c_str(), base[k].seed,
                            b.horizontal.rms_m);
            } else {
              std::snprintf(buf, sizeof buf, "tag %s seed %d: %.3f vs legacy %.3f m", tag.c_str(), base[k].seed,
                            it->second.horizontal.rms_m, b.horizontal.rms_m);
            }
            worst = buf;
          }
        }
      }
      std::printf("  target %s %s: no tag legacy tracks (>= %llu fixes) worse by > %.0f cm RMSE: %zu of %zu worse; "
                  "largest change %s -> %s\n", name.c_str(), cn, static_cast<unsigned long long>(kWarehouseTrackedFixes),
                  kWarehouseToleranceM * 100, worse, tracked, tracked ? worst.c_str() : "-",
                  tracked ? Verdict(worse == 0) : "n/a (legacy tracks no tag)");
    }
  }
  if (name == "paper-grid") {
    for (Estimator e : kEstimators) {
      if (!results.count(e)) continue;
      for (const RunResult& r : results.at(e)) {
        if (!r.has_points) {
          std::printf("  paper-grid per point, %s seed %d: no static points found in the truth\n", EstimatorName(e),
                      r.seed);
          continue;
        }
        const bool ok = r.points_passing == r.points.points && r.points.points > 0;
        std::printf("  target paper-grid per point (2 s settle), %s seed %d: every point mean <= %.0f cm and sigma "
                    "<= %.0f cm: %zu of %zu points pass, worst mean %.1f cm, worst sigma %.1f cm, average mean "
                    "%.1f cm -> %s\n", EstimatorName(e), r.seed, kGridMeanM * 100, kGridSigmaM * 100,
                    r.points_passing, r.points.points, r.points.max_mean_m * 100, r.points.max_sigma_m * 100,
                    r.points.mean_of_means_m * 100, Verdict(ok));
      }
    }
  }
  std::fflush(stdout);
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string DefaultUwbsim() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("uwbsim") : (self.parent_path() / "uwbsim").string();
}

}  // namespace
}  // namespace uwb::bench

int main(int argc, char** argv) {
  using namespace uwb::bench;
  CLI::App app{"accuracy_bench: accuracy of the estimators on the simulator scenarios (bench/README.md)"};
  Options o;
  std::string scenarios, fixed_height;
  for (const ScenarioSpec& s : kScenarios) scenarios += (scenarios.empty() ? "" : ",") + std::string(s.name);
  o.uwbsim = DefaultUwbsim();
  app.add_option("--scenarios", scenarios, "comma-separated scenario names (firmware/sim/scenarios/NAME.toml)")
      ->capture_default_str();
  app.add_option("--seeds", o.seeds, "seeds per scenario (1..N)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--duration", o.duration_s, "simulated seconds per seed (default: per scenario, see bench/README.md)")
      ->check(CLI::PositiveNumber);
  app.add_option("--keep", o.keep_dir, "keep every run's files and write HTML reports under DIR");
  app.add_option("--skip", o.skip_s, "do not score each tag's first S seconds of fixes")->check(CLI::NonNegativeNumber);
  app.add_flag("--no-diagnostics", o.no_diagnostics, "ignore rx/fp power in every scenario (ranges only)");
  app.add_option("--fixed-height", fixed_height,
                 "comma-separated scenarios to run in fixed-height mode (default: behind-walls,corridor)");
  app.add_flag("--breakdown", o.breakdown,
               "split the ekf and window errors by anchors heard in the last second and still/moving truth");
  app.add_flag("!--no-bounds", o.bounds, "do not give the trackers the site bounds (the scenario's floor box)");
  app.add_option("--uwbsim", o.uwbsim, "the uwbsim binary")->capture_default_str();
  app.add_option("--scenario-dir", o.scenario_dir, "scenario directory")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  o.scenarios = Split(scenarios);
  if (app.count("--fixed-height") > 0) {
    o.fixed_height = Split(fixed_height);
    o.fixed_height_given = true;
  }
  return Bench(o).Run();
}
