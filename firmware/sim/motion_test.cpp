// TagMotion: stop-and-go rests, walks, walk-through points, random rests and the end of a path.
#include "firmware/sim/motion.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb::sim {
namespace {

MotionSpec StopAndGo(std::vector<Eigen::Vector3d> points, double dwell_s, double speed_mps, bool loop) {
  MotionSpec m;
  m.kind = MotionKind::kStopAndGo;
  m.points = std::move(points);
  m.dwell_s = dwell_s;
  m.speed_mps = speed_mps;
  m.loop = loop;
  return m;
}

void ExpectAt(TagMotion& m, double t_s, const Eigen::Vector3d& want) {
  const Eigen::Vector3d got = m.PositionAt(t_s);
  EXPECT_LT((got - want).norm(), 1e-9) << "t = " << t_s << " s: (" << got.transpose() << ") want ("
                                       << want.transpose() << ")";
}

TEST(Motion, StopAndGoRestsThenWalksAndLoops) {
  // Rest 3 s at each point, walk at 1 m/s: (0,0) -> (2,0) -> (2,2) -> back to (0,0).
  TagMotion m(StopAndGo({{0, 0, 0.2}, {2, 0, 0.2}, {2, 2, 0.2}}, 3.0, 1.0, true));
  ExpectAt(m, 0.0, {0, 0, 0.2});
  ExpectAt(m, 2.9, {0, 0, 0.2});   // resting
  ExpectAt(m, 3.5, {0.5, 0, 0.2}); // walking
  ExpectAt(m, 5.0, {2, 0, 0.2});   // arrived
  ExpectAt(m, 7.9, {2, 0, 0.2});   // resting again
  ExpectAt(m, 9.0, {2, 1, 0.2});
  ExpectAt(m, 12.0, {2, 2, 0.2});  // rests 10..13
  const double back = 13.0 + std::sqrt(8.0);
  ExpectAt(m, 13.0 + std::sqrt(2.0), {1, 1, 0.2});
  ExpectAt(m, back + 2.9, {0, 0, 0.2});  // the second lap's first rest
  ExpectAt(m, back + 3.5, {0.5, 0, 0.2});
}

TEST(Motion, StopAndGoWithoutLoopStaysAtTheLastPoint) {
  TagMotion m(StopAndGo({{0, 0, 0}, {4, 0, 0}}, 2.0, 2.0, false));
  ExpectAt(m, 3.0, {2, 0, 0});
  ExpectAt(m, 4.0, {4, 0, 0});
  ExpectAt(m, 1000.0, {4, 0, 0});
}

TEST(Motion, StopAndGoPerPointRestsWalkThroughZero) {
  MotionSpec spec = StopAndGo({{0, 0, 0}, {2, 0, 0}, {2, 2, 0}}, 1.0, 1.0, false);
  spec.dwells_s = {4.0, 0.0, 1.0};  // (2,0) is a corner walked through
  TagMotion m(spec);
  ExpectAt(m, 3.9, {0, 0, 0});
  ExpectAt(m, 6.0, {2, 0, 0});
  ExpectAt(m, 7.0, {2, 1, 0});  // no rest at the corner
  ExpectAt(m, 8.0, {2, 2, 0});
  ExpectAt(m, 50.0, {2, 2, 0});
}

TEST(Motion, StopAndGoRandomRestsStayInRangeAndRepeatWithTheSeed) {
  MotionSpec spec = StopAndGo({{0, 0, 0}, {1, 0, 0}}, 5.0, 1.0, true);
  spec.dwell_jitter_s = 3.0;
  spec.seed = 11;
  TagMotion a(spec), b(spec);
  // Measure every rest (stretches where the position does not change) over many laps.
  std::vector<double> rests;
  Eigen::Vector3d last = a.PositionAt(0);
  double still_since = 0;
  for (double t = 0.01; t < 400; t += 0.01) {
    const Eigen::Vector3d p = a.PositionAt(t);
    EXPECT_EQ(p, b.PositionAt(t));
    if ((p - last).norm() > 1e-12) {
      if (t - still_since > 0.5) rests.push_back(t - 0.01 - still_since);
      still_since = t;
    }
    last = p;
  }
  ASSERT_GT(rests.size(), 30u);
  double lo = 1e9, hi = 0;
  for (double r : rests) {
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_GE(lo, 5.0 - 0.02);
  EXPECT_LE(hi, 8.0 + 0.02);
  EXPECT_GT(hi - lo, 1.5);  // they do vary
  spec.seed = 12;
  TagMotion c(spec);
  bool differs = false;
  for (double t = 0; t < 100 && !differs; t += 0.5) differs = c.PositionAt(t) != a.PositionAt(t);
  EXPECT_TRUE(differs);
}

TEST(Motion, StopAndGoWithNoTimeToSpendStaysPut) {
  MotionSpec spec = StopAndGo({{1, 1, 0}, {1, 1, 0}}, 1.0, 1.0, true);
  spec.dwells_s = {0.0, 0.0};
  TagMotion m(spec);
  ExpectAt(m, 100.0, {1, 1, 0});
}

}  // namespace
}  // namespace uwb::sim
