#include "sdk/uwbctl/plan_command.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon/store/survey_csv.h"
#include "firmware/sim/scenario.h"
#include "sdk/uwbctl/plan/plan_inputs.h"
#include "sdk/uwbctl/plan/plan_output.h"
#include "sdk/uwbctl/replay_command.h"

namespace uwb {
namespace {

struct PlanArgs {
  std::string scenario;
  std::optional<int> goal_anchors;
  std::optional<double> hdop;
  std::optional<double> grid_m;
  std::optional<double> max_range_m;
  std::string out_csv, out_svg, out_toml, out_points, survey;
  bool quiet = false;
};

bool WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

std::string AnchorsToml(const std::vector<Eigen::Vector3d>& anchors, uint32_t first_id) {
  std::string s;
  for (size_t i = 0; i < anchors.size(); ++i) {
    char b[160];
    std::snprintf(b, sizeof b, "[[anchors]]\nid = %u\nposition = [%.3f, %.3f, %.3f]\n\n",
                  static_cast<unsigned>(first_id + i), anchors[i].x(), anchors[i].y(), anchors[i].z());
    s += b;
  }
  return s;
}

int Run(const PlanArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const sim::ScenarioOrError loaded = sim::LoadScenario(a.scenario);
  if (!loaded.ok()) {
    std::fprintf(stderr, "uwbctl plan: %s\n", loaded.error().ToString().c_str());
    return kExitBadInput;
  }
  Result<PlanInputs> in = PlanInputsFromScenario(loaded.scenario());
  if (!in.ok()) {
    std::fprintf(stderr, "uwbctl plan: %s\n", in.status().message());
    return kExitBadInput;
  }
  if (a.goal_anchors) in->goal.min_anchors = *a.goal_anchors;
  if (a.hdop) in->goal.max_hdop = *a.hdop;
  if (a.grid_m) in->grid_m = *a.grid_m;
  if (a.max_range_m) in->goal.max_range_m = *a.max_range_m;

  Result<std::vector<Eigen::Vector3d>> points = EvaluationGrid(in->floor, in->rf, in->grid_m, in->tag_height_m);
  if (!points.ok()) {
    std::fprintf(stderr, "uwbctl plan: %s: %s\n", a.scenario.c_str(), points.status().message());
    return kExitBadInput;
  }

  std::vector<Eigen::Vector3d> anchors;
  std::vector<std::string> ids;
  CoverageReport coverage;
  size_t candidates = 0, unreachable = 0;
  if (!a.survey.empty()) {
    Result<std::vector<SurveyRow>> rows = LoadSurveyCsvFile(a.survey);
    if (!rows.ok()) {
      std::fprintf(stderr, "uwbctl plan: --survey: %s\n", rows.status().message());
      return kExitBadInput;
    }
    for (const SurveyRow& r : *rows) {
      anchors.push_back({r.x_m, r.y_m, r.z_m});
      ids.push_back(r.id);
    }
    if (!a.quiet) std::fprintf(stderr, "uwbctl plan: evaluating %zu surveyed anchors at %zu points\n",
                               anchors.size(), points->size());
    Result<CoverageReport> rep = EvaluateCoverage(in->rf, anchors, *points, in->goal);
    if (!rep.ok()) {
      std::fprintf(stderr, "uwbctl plan: %s\n", rep.status().message());
      return kExitBadInput;
    }
    coverage = std::move(*rep);
  } else {
    Result<std::vector<Eigen::Vector3d>> cands = GenerateCandidates(in->floor, in->rf, in->candidates);
    if (!cands.ok()) {
      std::fprintf(stderr, "uwbctl plan: %s: [plan]: %s\n", a.scenario.c_str(), cands.status().message());
      return kExitBadInput;
    }
    candidates = cands->size();
    if (!a.quiet) std::fprintf(stderr, "uwbctl plan: %zu candidates, %zu points (grid %.2f m at z %.2f m)\n",
                               candidates, points->size(), in->grid_m, in->tag_height_m);
    PlanRequest req;
    req.rf = in->rf;
    req.candidates = std::move(*cands);
    req.points = *points;
    req.goal = in->goal;
    std::string last_stage;
    int last_pct = -1;
    if (!a.quiet) {
      req.progress = [&](const char* stage, double f) {
        const int pct = static_cast<int>(std::floor(f * 10)) * 10;
        if (stage == last_stage && pct == last_pct) return;
        last_stage = stage;
        last_pct = pct;
        std::fprintf(stderr, "uwbctl plan: %s %d %%\n", stage, pct);
      };
    }
    Result<PlanResult> res = PlanAnchors(req);
    if (!res.ok()) {
      std::fprintf(stderr, "uwbctl plan: %s\n", res.status().message());
      return kExitBadInput;
    }
    anchors = res->anchors;
    for (size_t i = 0; i < anchors.size(); ++i) ids.push_back(AnchorId(in->first_anchor_id + static_cast<uint32_t>(i)));
    coverage = std::move(res->coverage);
    unreachable = res->unreachable.size();
    if (!a.quiet) std::fprintf(stderr, "uwbctl plan: greedy mounted %zu, pruning removed %zu\n",
                               res->greedy_mounted, res->pruned);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (!a.out_csv.empty() && !WriteText(a.out_csv, RenderSurveyCsv(anchors, ids))) {
    std::fprintf(stderr, "uwbctl plan: %s: cannot write\n", a.out_csv.c_str());
    return kExitOutput;
  }
  if (!a.out_toml.empty() && !WriteText(a.out_toml, AnchorsToml(anchors, in->first_anchor_id))) {
    std::fprintf(stderr, "uwbctl plan: %s: cannot write\n", a.out_toml.c_str());
    return kExitOutput;
  }
  if (!a.out_points.empty()) {
    std::string text = "x,y,z,los_anchors,hdop,meets_goal\n";
    for (const PointCoverage& p : coverage.points) {
      char b[160];
      std::snprintf(b, sizeof b, "%.3f,%.3f,%.3f,%d,%s,%d\n", p.position.x(), p.position.y(), p.position.z(),
                    p.los_anchors, std::isfinite(p.hdop) ? std::to_string(p.hdop).c_str() : "inf",
                    p.meets_goal ? 1 : 0);
      text += b;
    }
    if (!WriteText(a.out_points, text)) {
      std::fprintf(stderr, "uwbctl plan: %s: cannot write\n", a.out_points.c_str());
      return kExitOutput;
    }
  }
  if (!a.out_svg.empty()) {
    CoverageMap map;
    map.floor = &in->floor;
    map.rf = &in->rf;
    map.anchors = &anchors;
    map.ids = &ids;
    map.coverage = &coverage;
    map.goal = in->goal;
    map.grid_m = in->grid_m;
    map.title = "uwbctl plan " + a.scenario;
    if (!WriteText(a.out_svg, RenderCoverageSvg(map))) {
      std::fprintf(stderr, "uwbctl plan: %s: cannot write\n", a.out_svg.c_str());
      return kExitOutput;
    }
  }

  std::printf("%s: %s\n", a.survey.empty() ? "plan" : "survey", a.scenario.c_str());
  std::printf("goal: >= %d LOS anchors, HDOP <= %.2f%s\n", in->goal.min_anchors, in->goal.max_hdop,
              std::isfinite(in->goal.max_range_m) ? (", range <= " + std::to_string(in->goal.max_range_m) + " m").c_str()
                                                   : "");
  std::printf("anchors: %zu%s\n", anchors.size(),
              a.survey.empty() ? (" (of " + std::to_string(candidates) + " candidates)").c_str() : "");
  std::printf("coverage: %.1f %% (%zu of %zu points, grid %.2f m)\n", CoveragePercent(coverage), coverage.meeting_goal,
              coverage.points.size(), in->grid_m);
  if (a.survey.empty()) std::printf("unreachable: %zu points (the goal cannot be met there from any candidate)\n", unreachable);
  std::printf("worst HDOP: %s; fewest LOS anchors: %d\n",
              std::isfinite(coverage.worst_hdop) ? std::to_string(coverage.worst_hdop).c_str() : "inf",
              coverage.min_los_anchors);
  std::printf("time: %.2f s\n", seconds);
  for (size_t i = 0; i < anchors.size(); ++i)
    std::printf("  %s %.2f %.2f %.2f\n", ids[i].c_str(), anchors[i].x(), anchors[i].y(), anchors[i].z());
  return kExitOk;
}

}  // namespace

void AddPlanCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand("plan", "Propose anchor positions for a scenario's site (or evaluate a survey)");
  cmd->add_option("scenario", args->scenario, "SCENARIO.toml (uwbsim format; walls, obstacles, [plan])")->required();
  cmd->add_option("--goal-anchors", args->goal_anchors, "LOS anchors wanted at every point (3..32; [plan] min_anchors, 4)")
      ->check(CLI::Range(3, 32));
  cmd->add_option("--hdop", args->hdop, "HDOP bound ([plan] max_hdop, 1.5)")->check(CLI::PositiveNumber);
  cmd->add_option("--grid", args->grid_m, "Evaluation grid spacing, m ([plan] grid_m, 1.0)")->check(CLI::Range(0.05, 100.0));
  cmd->add_option("--max-range", args->max_range_m, "Longest link counted, m (default: the link budget)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out-csv", args->out_csv, "Write the anchors as a survey CSV (id,x,y,z; uwbd --survey)");
  cmd->add_option("--out-svg", args->out_svg, "Write an SVG coverage map");
  cmd->add_option("--out-toml", args->out_toml, "Write the anchors as scenario [[anchors]] tables");
  cmd->add_option("--out-points", args->out_points, "Write every grid point: x,y,z,los_anchors,hdop,meets_goal");
  cmd->add_option("--survey", args->survey, "Evaluate this survey CSV's anchors instead of planning");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args, exit_code] { *exit_code = Run(*args); });
}

}  // namespace uwb
