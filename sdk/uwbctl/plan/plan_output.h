// The outputs of `uwbctl plan`: the survey CSV of a layout and the SVG coverage map.
//
// Survey CSV: the format of daemon/store/survey_csv.h (what `uwbd --survey` loads and
// `uwbsim --write-survey` writes): header `id,x,y,z`, one row per anchor, ids "0x%02x" of
// first_id, first_id + 1, ... (the ids uwbsim gives anchors), positions in metres with 4 decimals.
//
// SVG coverage map: the floor (site frame, x right, y up; 20 px per metre plus a 50 px margin), one square
// per evaluated point (grid_m wide) coloured by its coverage, obstacles (grey, their footprint),
// walls (black lines), anchors (blue dots with their id) and a legend with the goal and the share.
// Colours: green = meets the goal; yellow = enough LOS anchors but HDOP above the bound; orange =
// one anchor short; red = two or more short. Host-only; pure functions.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry/site_bounds.h"
#include "daemon/scheduling/anchor_planner.h"
#include "daemon/scheduling/site_rf.h"

namespace uwb {

std::string AnchorId(uint32_t id);  // "0x%02x", as uwbsim

// A coverage share in percent rounded down to 0.1 (so 100.0 only when every point meets the goal).
double CoveragePercent(const CoverageReport& coverage);

std::string RenderSurveyCsv(const std::vector<Eigen::Vector3d>& anchors, const std::vector<std::string>& ids);

struct CoverageMap {
  const SiteBounds* floor = nullptr;
  const SiteRf* rf = nullptr;
  const std::vector<Eigen::Vector3d>* anchors = nullptr;
  const std::vector<std::string>* ids = nullptr;  // same size as anchors
  const CoverageReport* coverage = nullptr;
  CoverageGoal goal;
  double grid_m = 1.0;
  std::string title;
};

std::string RenderCoverageSvg(const CoverageMap& map);

}  // namespace uwb
