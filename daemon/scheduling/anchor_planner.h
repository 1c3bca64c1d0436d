// AnchorPlanner: where to mount anchors so that every point of a floor sees enough anchors in line
// of sight with a good geometry (issue 12, item 4), and the same coverage evaluation for a given
// survey.
//
// Units: metres, site frame (z up). Every link decision goes through SiteRf: an anchor "covers" a
// point when SiteRf::LineOfSight(anchor, point) and SiteRf::Heard(anchor, point) (the link budget
// with the planning margin), i.e. it is Heard in LOS.
//
// Goal (CoverageGoal): at every evaluated point at least `min_anchors` anchors Heard in LOS, and the
// HDOP of those anchors at most `max_hdop`. HDOP is the fixed-height HDOP of core/geometry
// ComputeDop(..., fixed_height_mode = true): the tag's height is known (the tag height of the
// evaluation grid) and x, y are estimated from range-only rows (the dashboard's "fixed_height"
// heatmap mode). It is used because anchors planned at one mounting height are coplanar, which the
// 3-D DOP rejects as degenerate. Default bound 1.5: with sigma_range 0.1 m that is an expected
// horizontal 1-sigma error of 0.15 m; four anchors in a square around a point give about 1.0-1.4.
// An optional max_range_m caps every link below the link budget's hearing range.
//
// Evaluation grid (EvaluationGrid): the centres of square cells of `grid_spacing_m` over the floor
// polygon's bounding box, kept when inside the floor and not inside any obstacle prism at the tag
// height (a tag cannot be inside a rack; those cells are not evaluated).
//
// Algorithm (PlanAnchors), deterministic for a given input:
//   1. the coverage matrix candidates x points (Heard in LOS, and the horizontal unit vector of the
//      range row) is computed once;
//   2. points that cannot meet the goal even with every candidate (and kept anchor) mounted are
//      "unreachable": reported, and not targeted (the planner never loops on them);
//   3. greedy set cover: repeatedly mount the candidate with the largest marginal gain over the
//      reachable points that do not meet the goal yet (gain = drop of the points' deficit: 1 for a
//      point that comes to meet the goal, plus the anchors missing below min_anchors, plus the HDOP
//      term 1 - max_hdop / hdop in [0, 1); so points newly covered weigh most and the HDOP gain
//      breaks ties), ties to the lowest candidate index;
//   4. pruning: remove a mounted (not kept) anchor when every point keeps its goal without it, in
//      the reverse order of mounting, until no anchor can go.
// Steps 2-4 use running sums per point (the information matrix of the horizontal range rows and the
// anchors' position moments, for ComputeDop's check that the anchors are not collinear in xy), so a
// point the greedy counts as met is met by ComputeDop too. The result's coverage comes from
// EvaluateCoverage on the final layout (ComputeDop), so the numbers are those of the evaluation
// alone. The coverage matrix is sparse: one list of (point, row) per candidate, over the points it
// covers (the "visibility bitsets" of the issue, as lists). Cost: about candidates x points link checks (each
// SiteRf::Blockers, only for pairs within the free-space hearing range) plus, per greedy step, one
// pass over the matrix. Not thread-safe for a shared request's progress callback; otherwise pure.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/site_bounds.h"
#include "daemon/scheduling/site_rf.h"

namespace uwb {

struct CoverageGoal {
  int min_anchors = 4;    // anchors Heard in LOS at every point, 3..32 (fixed-height HDOP needs >= 3)
  double max_hdop = 1.5;  // fixed-height HDOP bound, > 0 (may be +inf: no HDOP goal)
  double max_range_m = std::numeric_limits<double>::infinity();  // > 0: longest link counted, m
};

// Where anchors may be mounted (GenerateCandidates).
struct CandidateSpec {
  double mounting_height_m = 3.0;          // z of generated candidates
  bool on_outline = true;                  // along the edges of the floor polygon
  double outline_spacing_m = 2.0;          // > 0: distance between outline candidates along an edge
  double outline_inset_m = 0.3;            // >= 0: distance from the edge into the floor
  // Along every face of every obstacle footprint of the SiteRf (rack uprights, machine sides):
  // points `obstacle_face_spacing_m` apart, `obstacle_face_offset_m` outside the face. Kept only
  // when on the floor and not inside any obstacle at mounting height.
  bool on_obstacle_faces = false;
  double obstacle_face_spacing_m = 4.0;    // > 0
  double obstacle_face_offset_m = 0.2;     // >= 0
  // Along both faces of every interior wall of the SiteRf (RfWall), with the obstacle-face spacing
  // and offset: points on each side of the wall, kept when on the floor and not inside an obstacle.
  bool on_wall_faces = false;
  std::vector<Eigen::Vector2d> columns;    // one candidate at each (x, y), at mounting height
  std::vector<Eigen::Vector3d> explicit_points;  // as given (their own z)
};

// The generated candidates: outline points (edge by edge, starting at each vertex plus the inset),
// then obstacle-face points (obstacle by obstacle, edge by edge), then wall-face points (wall by
// wall, left side then right side of a -> b), then columns, then explicit
// points; duplicates (closer than 1 cm) dropped. kInvalidArgument for a bad spec (non-finite value,
// spacing <= 0, inset or offset < 0) or a floor that fails SiteBounds::Validate or has no polygon.
// `rf` supplies the obstacles and walls (only used with on_obstacle_faces / on_wall_faces).
Result<std::vector<Eigen::Vector3d>> GenerateCandidates(const SiteBounds& floor, const SiteRf& rf,
                                                        const CandidateSpec& spec);

// The evaluation points (see the header comment), row by row (y, then x). kInvalidArgument for a
// bad floor, spacing <= 0 or non-finite height; kOutOfRange when more than 1 000 000 points.
Result<std::vector<Eigen::Vector3d>> EvaluationGrid(const SiteBounds& floor, const SiteRf& rf,
                                                    double grid_spacing_m, double tag_height_m);

struct PointCoverage {
  Eigen::Vector3d position{0, 0, 0};
  int los_anchors = 0;  // anchors Heard in LOS
  double hdop = 0;      // fixed-height HDOP of those anchors; +inf when degenerate or < 3 anchors
  bool meets_goal = false;
};

struct CoverageReport {
  std::vector<PointCoverage> points;  // same order as the evaluated points
  size_t meeting_goal = 0;            // points meeting the goal
  double share = 0;                   // meeting_goal / points (1 when there are no points)
  double worst_hdop = 0;              // largest HDOP over the points (+inf if any is degenerate)
  int min_los_anchors = 0;            // smallest los_anchors over the points
};

// Coverage of `anchors` at `points`. kInvalidArgument for a bad goal, a non-finite anchor or point,
// or an rf that fails SiteRf::Validate.
Result<CoverageReport> EvaluateCoverage(const SiteRf& rf, const std::vector<Eigen::Vector3d>& anchors,
                                        const std::vector<Eigen::Vector3d>& points, const CoverageGoal& goal);

struct PlanRequest {
  SiteRf rf;
  std::vector<Eigen::Vector3d> candidates;  // where anchors may go (GenerateCandidates)
  std::vector<Eigen::Vector3d> keep;        // anchors already mounted: always in the plan
  std::vector<Eigen::Vector3d> points;      // where the goal applies (EvaluationGrid)
  CoverageGoal goal;
  // Optional progress: stage name ("coverage matrix", "greedy", "pruning", "evaluation") and the
  // fraction done in [0, 1]. Called on the calling thread.
  std::function<void(const char* stage, double fraction)> progress;
};

struct PlanResult {
  std::vector<Eigen::Vector3d> anchors;  // kept anchors first (in order), then the planned ones
  size_t kept = 0;                       // how many of `anchors` are kept ones
  std::vector<size_t> unreachable;       // indices into points: goal impossible from any candidate
  size_t greedy_mounted = 0;             // anchors the greedy pass mounted
  size_t pruned = 0;                     // of those, removed by pruning
  CoverageReport coverage;               // EvaluateCoverage of `anchors`
};

// kInvalidArgument for a bad goal, a non-finite candidate/kept anchor/point, an rf that fails
// Validate, or more than 100 000 candidates. An empty candidate list is fine (the kept anchors are
// evaluated; every point they do not cover is unreachable).
Result<PlanResult> PlanAnchors(const PlanRequest& request);

// The fixed-height HDOP from the information sums of the horizontal range-row components
// (sxx = sum ux^2, sxy = sum ux uy, syy = sum uy^2): sqrt((sxx + syy) / det); +inf when the matrix is
// (nearly) singular. Exposed for tests and the CLI's legend.
double HdopFromInformation(double sxx, double sxy, double syy);

}  // namespace uwb
