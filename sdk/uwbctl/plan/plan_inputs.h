// The inputs of `uwbctl plan` read from a uwbsim scenario (firmware/sim/scenario.h): the floor, the
// RF/LOS model (walls and obstacle boxes as SiteRf prisms, the scenario's channel), the candidate
// spec and the goal of its [plan] table. Host-only; pure functions.
//
// Frames and units: the scenario's site frame, metres, dB.
//   floor      [site] floor polygon, or the box [0, size_x] x [0, size_y] when none is given;
//   rf         walls -> RfWall (same ends, height, attenuation), obstacles -> RfObstacle (the box's
//              rectangle footprint, z range, attenuation); RfModel from [channel] (tx power, path
//              loss at 1 m plus the simulator's +1.8 dB on channel 9, exponent, sensitivity,
//              interference floor, capture) with [plan] planning_margin_db;
//   candidates CandidateSpec from [plan] (outline, obstacle faces, wall faces, columns, candidates);
//   goal       [plan] min_anchors, max_hdop, max_range_m (0 = none).
#pragma once

#include "core/common/status.h"
#include "core/geometry/site_bounds.h"
#include "daemon/scheduling/anchor_planner.h"
#include "daemon/scheduling/site_rf.h"
#include "firmware/sim/scenario.h"

namespace uwb {

struct PlanInputs {
  SiteBounds floor;
  SiteRf rf;
  CandidateSpec candidates;
  CoverageGoal goal;
  double grid_m = 1.0;
  double tag_height_m = 1.0;
  uint32_t first_anchor_id = 256;
};

// kInvalidArgument naming the scenario file and the problem (a floor that fails validation, a site
// size <= 0, an RF model that fails SiteRf::Validate).
Result<PlanInputs> PlanInputsFromScenario(const sim::Scenario& scenario);

}  // namespace uwb
