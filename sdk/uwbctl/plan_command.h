// `uwbctl plan SCENARIO.toml [--goal-anchors N] [--hdop H] [--grid M] [--max-range M]
//  [--out-csv SURVEY.csv] [--out-svg COVERAGE.svg] [--out-toml ANCHORS.toml] [--out-points POINTS.csv] [--survey EXISTING.csv]
//  [--quiet]`: anchor planning (daemon/scheduling/anchor_planner.h) for the site of a uwbsim
// scenario (its floor, walls, obstacles, channel and [plan] table; sdk/uwbctl/plan/plan_inputs.h).
// Without --survey it proposes a layout; with --survey it evaluates that survey's anchors instead.
// --out-points writes the per-point coverage (x,y,z,los_anchors,hdop,meets_goal; hdop "inf" when
// there is no fix). Command-line values override the [plan] table. stdout: a summary (anchors, coverage, worst HDOP,
// time); stderr: progress by stage (unless --quiet) and errors.
// Exit codes: 0 success, 1 usage error, 2 bad input (scenario, survey, goal), 3 an output file
// cannot be written. Docs: docs/operations.md ("Planning anchors").
#pragma once

#include <CLI/CLI.hpp>

namespace uwb {

void AddPlanCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
