// plan_bench: wall time of the anchor planner (the work of `uwbctl plan`: candidates, evaluation
// grid, coverage matrix, greedy, pruning, evaluation) on the shipped warehouse.toml and hall.toml,
// at the [plan] grid and at half of it. Prints one line per case (median of 3 runs); asserts nothing.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "daemon/scheduling/anchor_planner.h"
#include "firmware/sim/scenario.h"
#include "sdk/uwbctl/plan/plan_inputs.h"

namespace {

int Case(const std::string& name, double grid_scale) {
  const std::string path = std::string(UWB_SCENARIO_DIR) + "/" + name + ".toml";
  const uwb::sim::ScenarioOrError s = uwb::sim::LoadScenario(path);
  if (!s.ok()) {
    std::fprintf(stderr, "plan_bench: %s\n", s.error().ToString().c_str());
    return 1;
  }
  uwb::Result<uwb::PlanInputs> in = uwb::PlanInputsFromScenario(s.scenario());
  if (!in.ok()) {
    std::fprintf(stderr, "plan_bench: %s\n", in.status().message());
    return 1;
  }
  std::vector<double> times;
  uwb::PlanResult last;
  size_t candidates = 0, points = 0;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    auto cands = uwb::GenerateCandidates(in->floor, in->rf, in->candidates);
    auto grid = uwb::EvaluationGrid(in->floor, in->rf, in->grid_m * grid_scale, in->tag_height_m);
    if (!cands.ok() || !grid.ok()) return 1;
    uwb::PlanRequest req;
    req.rf = in->rf;
    req.candidates = std::move(*cands);
    req.points = std::move(*grid);
    req.goal = in->goal;
    candidates = req.candidates.size();
    points = req.points.size();
    auto res = uwb::PlanAnchors(req);
    if (!res.ok()) return 1;
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    last = std::move(*res);
  }
  std::sort(times.begin(), times.end());
  std::printf("%-10s grid %.2f m: %6zu points %4zu candidates -> %3zu anchors, %6zu points meet the goal, worst HDOP %.2f; "
              "%.3f s (median of 3)\n",
              name.c_str(), in->grid_m * grid_scale, points, candidates, last.anchors.size(),
              last.coverage.meeting_goal, last.coverage.worst_hdop, times[1]);
  return 0;
}

}  // namespace

int main() {
  int rc = 0;
  for (const char* name : {"warehouse", "hall"})
    for (double scale : {1.0, 0.5}) rc |= Case(name, scale);
  return rc;
}
