#include "sdk/uwbctl/replay/static_points.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb {
namespace {

constexpr int64_t kStepNs = 100'000'000;  // 10 Hz

TrackPoint At(int64_t t_ns, double x, double y) {
  TrackPoint p;
  p.t_ns = t_ns;
  p.x = x;
  p.y = y;
  return p;
}

// A stops-like truth at 10 Hz: (0,0) for 10 s, a jump to (1,0) for 10 s, a 5 s walk to (3,0), a
// 2 s rest there (too short to count), a walk to (4,0) and 8 s at rest; then (0,0) again for 6 s.
std::vector<TrackPoint> StopsTruth() {
  std::vector<TrackPoint> t;
  int64_t now = 0;
  const auto rest = [&](double x, double y, double seconds) {
    for (int i = 0; i < int(std::lround(seconds * 10)); ++i, now += kStepNs) t.push_back(At(now, x, y));
  };
  const auto walk = [&](double x0, double x1, double seconds) {
    const int n = int(std::lround(seconds * 10));
    for (int i = 1; i <= n; ++i, now += kStepNs) t.push_back(At(now, x0 + (x1 - x0) * i / n, 0));
  };
  rest(0, 0, 10);
  rest(1, 0, 10);
  walk(1, 3, 5);
  rest(3, 0, 2);
  walk(3, 4, 2);
  rest(4, 0, 8);
  rest(0, 0, 6);
  return t;
}

TEST(StaticPointsTest, DetectsTheStopsOfAStopsLikeTruth) {
  const std::vector<Dwell> d = DetectDwells(StopsTruth(), DwellOptions{});
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[0].x, 0);
  EXPECT_EQ(d[0].start_ns, 0);
  EXPECT_EQ(d[0].end_ns, 99 * kStepNs);
  EXPECT_EQ(d[1].x, 1);
  EXPECT_EQ(d[1].start_ns, 100 * kStepNs);  // arrival: the first row at the new point
  EXPECT_EQ(d[2].x, 4);                     // (3,0) rested 2 s only (< min_dwell_s = 5 s)
  EXPECT_EQ(d[2].end_ns - d[2].start_ns, 80 * kStepNs);  // from the walk's last row, at (4,0)
  EXPECT_EQ(d[3].x, 0);
}

TEST(StaticPointsTest, SettleRuleExcludesTheJumpAndVisitsMerge) {
  const std::vector<TrackPoint> truth = StopsTruth();
  // Estimates at every truth row: 1 m off for the first 2 s after arriving at (1,0) (the jump),
  // then alternately 0.1 / 0.2 m off; 0.05 m off everywhere else.
  std::vector<TrackPoint> est;
  for (const TrackPoint& t : truth) {
    double e = 0.05;
    if (t.x == 1 && t.y == 0) {
      const int64_t since = t.t_ns - 100 * kStepNs;
      e = since < 2'000'000'000 ? 1.0 : ((since / kStepNs) % 2 ? 0.2 : 0.1);
    }
    est.push_back(At(t.t_ns, t.x, t.y + e));
  }
  const Tracks truth_tracks{{"t", truth}};
  const AccuracyReport report = ScoreTracks({{"t", est}}, truth_tracks, 0);
  const std::vector<PointAccuracy> points = ScoreStaticPoints(report, truth_tracks, DwellOptions{});
  ASSERT_EQ(points.size(), 3u);  // (0,0) visited twice is one point
  EXPECT_EQ(points[0].x, 0);
  EXPECT_EQ(points[0].dwells, 2u);
  EXPECT_EQ(points[0].horizontal.count, 80u + 40u);  // 10 s and 6 s visits minus 2 s settle each
  EXPECT_NEAR(points[0].horizontal.mean_m, 0.05, 1e-9);

  const PointAccuracy& b = points[1];
  EXPECT_EQ(b.x, 1);
  EXPECT_EQ(b.settling, 20u);           // the 2 s after arrival
  EXPECT_EQ(b.horizontal.count, 80u);
  EXPECT_LT(b.horizontal.max_m, 0.21);  // the 1 m jump is not scored
  EXPECT_NEAR(b.horizontal.mean_m, 0.15, 1e-9);
  EXPECT_NEAR(b.sigma_2d_m, std::sqrt(80 * 0.0025 / 79), 1e-9);  // sample sigma of +-0.05
  EXPECT_EQ(points[2].x, 4);

  const StaticPointsSummary s = SummarisePoints(points);
  EXPECT_EQ(s.points, 3u);
  EXPECT_NEAR(s.max_mean_m, 0.15, 1e-9);
  EXPECT_NEAR(s.mean_of_means_m, (0.05 + 0.15 + 0.05) / 3, 1e-9);

  // A longer settle scores fewer fixes; a settle longer than the rest scores none at that point.
  DwellOptions long_settle;
  long_settle.settle_s = 9;
  const std::vector<PointAccuracy> late = ScoreStaticPoints(report, truth_tracks, long_settle);
  EXPECT_EQ(late[1].horizontal.count, 10u);
  EXPECT_EQ(late[2].horizontal.count, 0u);
}

TEST(StaticPointsTest, MovingTruthHasNoPoints) {
  std::vector<TrackPoint> t;
  for (int i = 0; i < 600; ++i) t.push_back(At(i * kStepNs, i * 0.1, 0));
  EXPECT_TRUE(DetectDwells(t, DwellOptions{}).empty());
}

}  // namespace
}  // namespace uwb
