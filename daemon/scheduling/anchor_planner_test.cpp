// AnchorPlanner: coverage on a hand-checked room, unreachable points, greedy + pruning, the grid and
// the candidates.
#include "daemon/scheduling/anchor_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace uwb {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// 10 x 10 m room, one 3 m wall from (5, 0) to (5, 6); four corner anchors at 2.5 m (below the wall
// top, so the wall blocks them); tags at 1 m. Every link is shorter than the 17.8 m hearing range.
SiteRf RoomWithWall() { return SiteRf(RfModel{}, {RfWall{{5, 0}, {5, 6}, 3.0, 6.0}}, {}); }
const std::vector<Eigen::Vector3d> kCorners = {{0.5, 0.5, 2.5}, {9.5, 0.5, 2.5}, {0.5, 9.5, 2.5}, {9.5, 9.5, 2.5}};

TEST(AnchorPlannerTest, CoverageCountsLosAnchorsByHand) {
  // (2, 2): the two west corners; the lines to (9.5, 0.5) and (9.5, 9.5) cross x = 5 at y 1.6 and 5.
  // (2, 8): west corners and (9.5, 9.5) (crosses x = 5 at y 8.6, past the wall's end at 6).
  // (8, 8): east corners and (0.5, 9.5) (x = 5 at y 8.6); (0.5, 0.5) crosses at y 5.
  // (8, 2): the two east corners only. (5, 9): beyond the wall's end, all four.
  const std::vector<Eigen::Vector3d> pts = {{2, 2, 1}, {2, 8, 1}, {8, 8, 1}, {8, 2, 1}, {5, 9, 1}};
  const Result<CoverageReport> rep = EvaluateCoverage(RoomWithWall(), kCorners, pts, CoverageGoal{});
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  ASSERT_EQ(rep->points.size(), 5u);
  EXPECT_EQ(rep->points[0].los_anchors, 2);
  EXPECT_EQ(rep->points[1].los_anchors, 3);
  EXPECT_EQ(rep->points[2].los_anchors, 3);
  EXPECT_EQ(rep->points[3].los_anchors, 2);
  EXPECT_EQ(rep->points[4].los_anchors, 4);
  EXPECT_TRUE(std::isinf(rep->points[0].hdop));  // two anchors: no fixed-height fix
  EXPECT_TRUE(std::isfinite(rep->points[1].hdop));
  EXPECT_EQ(rep->meeting_goal, 1u);              // only (5, 9) has 4
  EXPECT_TRUE(rep->points[4].meets_goal);
  EXPECT_DOUBLE_EQ(rep->share, 0.2);
  EXPECT_EQ(rep->min_los_anchors, 2);
  EXPECT_TRUE(std::isinf(rep->worst_hdop));
}

TEST(AnchorPlannerTest, HdopOfFourSymmetricAnchorsIsDistanceOverHorizontalDistance) {
  // Centre of the room without the wall: four anchors on the diagonals at horizontal distance h and
  // 1.5 m above: sxx = syy = 2 (h/d)^2, sxy = 0, so HDOP = sqrt(2 / (2 (h/d)^2)) = d / h.
  const SiteRf open;
  const Result<CoverageReport> rep = EvaluateCoverage(open, kCorners, {{5, 5, 1}}, CoverageGoal{});
  ASSERT_TRUE(rep.ok());
  const double h = std::sqrt(2 * 4.5 * 4.5), d = std::sqrt(h * h + 1.5 * 1.5);
  EXPECT_NEAR(rep->points[0].hdop, d / h, 1e-9);
  EXPECT_NEAR(HdopFromInformation(2 * (h / d) * (h / d), 0, 2 * (h / d) * (h / d)), d / h, 1e-12);
  EXPECT_TRUE(std::isinf(HdopFromInformation(1, 1, 1)));  // collinear rows
}

TEST(AnchorPlannerTest, FarAnchorsAreNotHeard) {
  // 40 m away in the open: beyond the free-space hearing range with the 6 dB margin (17.8 m).
  const Result<CoverageReport> rep =
      EvaluateCoverage(SiteRf{}, {{0, 0, 2}, {40, 0, 2}}, {{1, 1, 1}}, CoverageGoal{});
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->points[0].los_anchors, 1);
}

TEST(AnchorPlannerTest, UnreachablePointsAreReportedAndNotChased) {
  // Only the corners as candidates: (2, 2) can never see more than two, (5, 9) needs all four.
  PlanRequest req;
  req.rf = RoomWithWall();
  req.candidates = kCorners;
  req.points = {{2, 2, 1}, {5, 9, 1}};
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_EQ(res->unreachable, std::vector<size_t>{0});
  EXPECT_EQ(res->anchors.size(), 4u);
  EXPECT_EQ(res->coverage.meeting_goal, 1u);
  EXPECT_FALSE(res->coverage.points[0].meets_goal);
}

TEST(AnchorPlannerTest, NoCandidatesMeansEverythingUnreachable) {
  PlanRequest req;
  req.points = {{1, 1, 1}, {2, 2, 1}};
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res->unreachable.size(), 2u);
  EXPECT_TRUE(res->anchors.empty());
  EXPECT_EQ(res->coverage.share, 0.0);
}

// A set-cover instance built from the hearing range (17.74 m horizontally at 1.5 m height
// difference), goal 3 anchors and no HDOP bound. Points on the x axis at -16 (p5), 0, 1, 11, 12 and
// 28 (p6). Three candidates at x = 6 hear the middle four (gain 4 each: greedy takes them first);
// three at x = -8 hear p5, 0 and 1; three at x = 20 hear 11, 12 and p6. Once the last six are
// mounted (needed for p5 and p6), the first three are redundant: pruning removes them.
TEST(AnchorPlannerTest, PruningRemovesAnchorsTheGreedyMadeRedundantAndKeepsTheGoal) {
  PlanRequest req;
  for (double x : {6.0, -8.0, 20.0})
    for (double y : {-1.0, 0.0, 1.0}) req.candidates.push_back({x, y, 2.5});
  for (double x : {-16.0, 0.0, 1.0, 11.0, 12.0, 28.0}) req.points.push_back({x, 0, 1});
  req.goal.min_anchors = 3;
  req.goal.max_hdop = kInf;
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_TRUE(res->unreachable.empty());
  EXPECT_EQ(res->greedy_mounted, 9u);
  EXPECT_EQ(res->pruned, 3u);
  ASSERT_EQ(res->anchors.size(), 6u);
  for (const auto& a : res->anchors) EXPECT_NE(a.x(), 6.0);
  EXPECT_EQ(res->coverage.meeting_goal, 6u);
  for (const auto& p : res->coverage.points) EXPECT_GE(p.los_anchors, 3);
}

TEST(AnchorPlannerTest, PlannedRoomMeetsTheGoalAndNoAnchorIsSpare) {
  // The room with the wall, candidates every 1 m on the outline and on both faces of the wall.
  const SiteBounds floor = SiteBounds::Box(0, 0, 10, 10);
  CandidateSpec spec;
  spec.mounting_height_m = 2.5;
  spec.outline_spacing_m = 1.0;
  for (double y = 0.5; y < 6; y += 1.0) {
    spec.columns.push_back({4.8, y});
    spec.columns.push_back({5.2, y});
  }
  const Result<std::vector<Eigen::Vector3d>> cands = GenerateCandidates(floor, RoomWithWall(), spec);
  ASSERT_TRUE(cands.ok());
  PlanRequest req;
  req.rf = RoomWithWall();
  req.candidates = *cands;
  const Result<std::vector<Eigen::Vector3d>> grid = EvaluationGrid(floor, req.rf, 1.0, 1.0);
  ASSERT_TRUE(grid.ok());
  req.points = *grid;
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_TRUE(res->unreachable.empty());
  EXPECT_EQ(res->coverage.share, 1.0);
  EXPECT_LE(res->coverage.worst_hdop, 1.5);
  EXPECT_GE(res->coverage.min_los_anchors, 4);
  // Pruned to a minimal layout: without any one anchor, some point fails.
  for (size_t i = 0; i < res->anchors.size(); ++i) {
    std::vector<Eigen::Vector3d> fewer = res->anchors;
    fewer.erase(fewer.begin() + static_cast<std::ptrdiff_t>(i));
    const Result<CoverageReport> rep = EvaluateCoverage(req.rf, fewer, req.points, req.goal);
    ASSERT_TRUE(rep.ok());
    EXPECT_LT(rep->share, 1.0) << "anchor " << i << " is spare";
  }
  // Deterministic.
  const Result<PlanResult> again = PlanAnchors(req);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->anchors, res->anchors);
}

TEST(AnchorPlannerTest, KeptAnchorsStayAndCount) {
  PlanRequest req;
  req.rf = SiteRf{};
  req.keep = kCorners;  // an open room: the corners already meet the goal at the centre
  req.candidates = {{5, 0.5, 2.5}, {5, 9.5, 2.5}};
  req.points = {{5, 5, 1}};
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res->kept, 4u);
  EXPECT_EQ(res->anchors, kCorners);
  EXPECT_EQ(res->greedy_mounted, 0u);
}

TEST(AnchorPlannerTest, GridSkipsObstaclesAndStaysOnTheFloor) {
  const SiteRf rf(RfModel{}, {}, {RfObstacle{{{2, 2}, {4, 2}, {4, 4}, {2, 4}}, 0.0, 3.0, 10.0}});
  const Result<std::vector<Eigen::Vector3d>> grid = EvaluationGrid(SiteBounds::Box(0, 0, 10, 10), rf, 1.0, 1.0);
  ASSERT_TRUE(grid.ok());
  EXPECT_EQ(grid->size(), 96u);  // 100 cells minus the 4 under the rack
  // Above the rack (tag at 3.5 m) nothing is skipped.
  EXPECT_EQ(EvaluationGrid(SiteBounds::Box(0, 0, 10, 10), rf, 1.0, 3.5)->size(), 100u);
  // An L-shaped floor: the cut-out corner is not evaluated.
  SiteBounds l;
  const Vector2 v[] = {{0, 0}, {10, 0}, {10, 5}, {5, 5}, {5, 10}, {0, 10}};
  for (const Vector2& p : v) l.vertices[l.vertex_count++] = p;
  EXPECT_EQ(EvaluationGrid(l, SiteRf{}, 1.0, 1.0)->size(), 75u);
  EXPECT_FALSE(EvaluationGrid(l, SiteRf{}, 0.0, 1.0).ok());
}

TEST(AnchorPlannerTest, OutlineCandidatesAreInsetFromEveryEdge) {
  CandidateSpec spec;
  spec.mounting_height_m = 6.0;
  spec.outline_spacing_m = 5.0;
  spec.columns = {{5, 5}};
  const Result<std::vector<Eigen::Vector3d>> c = GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), SiteRf{}, spec);
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->size(), 9u);  // 2 per edge + the column
  for (const auto& p : *c) {
    EXPECT_EQ(p.z(), 6.0);
    EXPECT_GE(p.x(), 0.3 - 1e-9);
    EXPECT_LE(p.x(), 9.7 + 1e-9);
    EXPECT_GE(p.y(), 0.3 - 1e-9);
    EXPECT_LE(p.y(), 9.7 + 1e-9);
  }
  EXPECT_EQ(c->back(), Eigen::Vector3d(5, 5, 6));
  spec.outline_spacing_m = 0;
  EXPECT_FALSE(GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), SiteRf{}, spec).ok());
}

TEST(AnchorPlannerTest, EmptyRoomTakesTheFourCornersAndIgnoresUselessCandidates) {
  // Open 10 x 10 room, grid 1 m at 1 m height (100 points). Candidates: a far one (60 m: never
  // heard), one inside a closed box (every link leaves the box: blocked), and the four corners.
  // The two useless ones reach no point, so the plan is exactly the corners, every point sees all
  // four (the longest link, 12.8 m, is inside the 17.8 m hearing range) and coverage is 100 / 100.
  const SiteRf rf(RfModel{}, {}, {RfObstacle{{{20, 20}, {22, 20}, {22, 22}, {20, 22}}, 0.0, 5.0, 10.0}});
  PlanRequest req;
  req.rf = rf;
  req.candidates = {{60, 60, 2.5}, {21, 21, 2.5}, kCorners[0], kCorners[1], kCorners[2], kCorners[3]};
  req.points = *EvaluationGrid(SiteBounds::Box(0, 0, 10, 10), rf, 1.0, 1.0);
  ASSERT_EQ(req.points.size(), 100u);
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  ASSERT_EQ(res->anchors.size(), 4u);
  std::vector<Eigen::Vector3d> got = res->anchors;
  std::sort(got.begin(), got.end(), [](const auto& a, const auto& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  EXPECT_EQ(got, (std::vector<Eigen::Vector3d>{kCorners[0], kCorners[2], kCorners[1], kCorners[3]}));
  EXPECT_EQ(res->coverage.meeting_goal, 100u);
  EXPECT_EQ(res->coverage.share, 1.0);
  EXPECT_EQ(res->coverage.min_los_anchors, 4);
  EXPECT_LE(res->coverage.worst_hdop, 1.5);
  EXPECT_TRUE(res->unreachable.empty());
}

TEST(AnchorPlannerTest, AWallSplittingTheRoomForcesAnchorsOnBothSides) {
  // 20 x 10 m, a 4 m wall from (10, 0) to (10, 10) (higher than the 3 m anchors: nothing crosses).
  // Each half needs its own 4 anchors: at least 8 in all, at least 4 with x < 10 and 4 with x > 10.
  const SiteRf rf(RfModel{}, {RfWall{{10, 0}, {10, 10}, 4.0, 6.0}}, {});
  const SiteBounds floor = SiteBounds::Box(0, 0, 20, 10);
  CandidateSpec spec;
  spec.outline_spacing_m = 2.5;
  spec.columns = {{9.7, 0.3}, {9.7, 9.7}, {10.3, 0.3}, {10.3, 9.7}};  // the wall's ends, both faces
  PlanRequest req;
  req.rf = rf;
  req.candidates = *GenerateCandidates(floor, rf, spec);
  req.points = *EvaluationGrid(floor, rf, 1.0, 1.0);
  ASSERT_EQ(req.points.size(), 200u);
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  int west = 0, east = 0;
  for (const auto& a : res->anchors) (a.x() < 10 ? west : east)++;
  EXPECT_GE(west, 4);
  EXPECT_GE(east, 4);
  EXPECT_EQ(res->coverage.share, 1.0);
  // Check by hand on the plan: a west point sees only west anchors.
  const Result<CoverageReport> one = EvaluateCoverage(rf, res->anchors, {{5, 5, 1}}, req.goal);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->points[0].los_anchors, west);
}

TEST(AnchorPlannerTest, MaxRangeCapsTheLinks) {
  CoverageGoal g;
  g.max_range_m = 5.0;
  // Corners to the centre: sqrt(2 * 4.5^2 + 1.5^2) = 6.54 m > 5: none counts; with 7 m all four.
  Result<CoverageReport> rep = EvaluateCoverage(SiteRf{}, kCorners, {{5, 5, 1}}, g);
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->points[0].los_anchors, 0);
  g.max_range_m = 7.0;
  rep = EvaluateCoverage(SiteRf{}, kCorners, {{5, 5, 1}}, g);
  EXPECT_EQ(rep->points[0].los_anchors, 4);
  g.max_range_m = 0;
  EXPECT_FALSE(EvaluateCoverage(SiteRf{}, kCorners, {{5, 5, 1}}, g).ok());
}

TEST(AnchorPlannerTest, ObstacleFaceCandidatesSitOutsideEveryFace) {
  // A 6 x 2 rack (counter-clockwise) in a 10 x 10 room, spacing 4: the long faces get 2 points
  // (6 / 4 rounds up), the short faces 1, each 0.2 m outside the face.
  const SiteRf rf(RfModel{}, {}, {RfObstacle{{{2, 4}, {8, 4}, {8, 6}, {2, 6}}, 0.0, 4.0, 10.0}});
  CandidateSpec spec;
  spec.on_outline = false;
  spec.on_obstacle_faces = true;
  spec.mounting_height_m = 3.0;
  const Result<std::vector<Eigen::Vector3d>> c = GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), rf, spec);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const std::vector<Eigen::Vector3d> want = {{3.5, 3.8, 3}, {6.5, 3.8, 3}, {8.2, 5, 3},
                                             {6.5, 6.2, 3}, {3.5, 6.2, 3}, {1.8, 5, 3}};
  ASSERT_EQ(c->size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(((*c)[i] - want[i]).norm(), 0, 1e-9) << i;
  // Clockwise footprint: the same points (outside is still outside).
  const SiteRf cw(RfModel{}, {}, {RfObstacle{{{2, 6}, {8, 6}, {8, 4}, {2, 4}}, 0.0, 4.0, 10.0}});
  const Result<std::vector<Eigen::Vector3d>> c2 = GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), cw, spec);
  ASSERT_TRUE(c2.ok());
  for (const auto& p : *c2) EXPECT_FALSE(p.y() > 4 && p.y() < 6 && p.x() > 2 && p.x() < 8);
  spec.obstacle_face_spacing_m = 0;
  EXPECT_FALSE(GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), rf, spec).ok());
}

TEST(AnchorPlannerTest, WallFaceCandidatesSitOnBothSides) {
  // A 6 m wall from (2, 5) to (8, 5), spacing 4: two pieces, each side 0.2 m off: left (+y) first.
  const SiteRf rf(RfModel{}, {RfWall{{2, 5}, {8, 5}, 3.0, 6.0}}, {});
  CandidateSpec spec;
  spec.on_outline = false;
  spec.on_wall_faces = true;
  const Result<std::vector<Eigen::Vector3d>> c = GenerateCandidates(SiteBounds::Box(0, 0, 10, 10), rf, spec);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const std::vector<Eigen::Vector3d> want = {{3.5, 5.2, 3}, {6.5, 5.2, 3}, {3.5, 4.8, 3}, {6.5, 4.8, 3}};
  ASSERT_EQ(c->size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(((*c)[i] - want[i]).norm(), 0, 1e-9) << i;
}

TEST(AnchorPlannerTest, CollinearAnchorsGiveNoFixAndThePlannerKnowsIt) {
  // Three candidates on the line y = 0 and one off it. At (5, 4) the three on the line have a finite
  // information-matrix HDOP, but ComputeDop refuses anchors collinear in xy (mirror ambiguity), so
  // they do not meet a goal of 3 anchors with an HDOP bound: the plan must take the off-line one.
  PlanRequest req;
  req.candidates = {{0, 0, 3}, {5, 0, 3}, {10, 0, 3}, {5, 8, 3}};
  req.points = {{5, 4, 1}, {3, 3, 1}};
  req.goal.min_anchors = 3;
  req.goal.max_hdop = 10;
  const Result<CoverageReport> line =
      EvaluateCoverage(SiteRf{}, {req.candidates[0], req.candidates[1], req.candidates[2]}, req.points, req.goal);
  ASSERT_TRUE(line.ok());
  EXPECT_EQ(line->points[0].los_anchors, 3);
  EXPECT_TRUE(std::isinf(line->points[0].hdop));
  EXPECT_EQ(line->meeting_goal, 0u);
  const Result<PlanResult> res = PlanAnchors(req);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_TRUE(res->unreachable.empty());
  EXPECT_NE(std::find(res->anchors.begin(), res->anchors.end(), req.candidates[3]), res->anchors.end());
  EXPECT_EQ(res->coverage.meeting_goal, 2u);
  EXPECT_EQ(res->anchors.size(), 3u);  // two of the line and the off-line one suffice
}

TEST(AnchorPlannerTest, BadInputIsRefused) {
  PlanRequest req;
  req.goal.min_anchors = 2;
  EXPECT_EQ(PlanAnchors(req).status().code(), StatusCode::kInvalidArgument);
  req.goal = CoverageGoal{};
  req.candidates = {{std::nan(""), 0, 0}};
  EXPECT_EQ(PlanAnchors(req).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EvaluateCoverage(SiteRf{}, {}, {{0, 0, 0}}, CoverageGoal{4, -1, kInf}).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace uwb
