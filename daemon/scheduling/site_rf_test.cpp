// SiteRf: blockers, attenuation, link budget thresholds.
#include "daemon/scheduling/site_rf.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

SiteRf Room() {
  RfWall wall{{5, 0}, {5, 10}, 3.0, 6.0};
  RfObstacle rack{{{10, 2}, {14, 2}, {14, 4}, {10, 4}}, 0.0, 4.0, 10.0};
  return SiteRf(RfModel{}, {wall}, {rack});
}

TEST(SiteRfTest, WallBlocksBelowItsHeightOnly) {
  const SiteRf rf = Room();
  EXPECT_EQ(rf.Blockers({1, 5, 1}, {8, 5, 1}), 1);
  EXPECT_EQ(rf.Blockers({1, 5, 5}, {8, 5, 5}), 0);  // over the 3 m wall
  EXPECT_EQ(rf.Blockers({1, 5, 1}, {4, 5, 1}), 0);  // stops short of it
  EXPECT_DOUBLE_EQ(rf.AttenuationDb({1, 5, 1}, {8, 5, 1}), 6.0);
}

TEST(SiteRfTest, ObstacleBlocksThroughItsPrism) {
  const SiteRf rf = Room();
  EXPECT_EQ(rf.Blockers({8, 3, 1}, {16, 3, 1}), 1);   // through the rack
  EXPECT_EQ(rf.Blockers({8, 3, 6}, {16, 3, 6}), 0);   // above it
  EXPECT_EQ(rf.Blockers({8, 3, 6}, {16, 3, 1}), 1);   // down into it
  EXPECT_EQ(rf.Blockers({8, 1, 1}, {16, 1, 1}), 0);   // beside it
  EXPECT_EQ(rf.Blockers({12, 3, 1}, {12, 3, 2}), 1);  // inside it
  EXPECT_EQ(rf.Blockers({1, 3, 1}, {16, 3, 1}), 2);   // wall and rack
  EXPECT_DOUBLE_EQ(rf.AttenuationDb({1, 3, 1}, {16, 3, 1}), 16.0);
}

TEST(SiteRfTest, LinkBudgetThresholds) {
  SiteRf rf;
  // Free space: -14.3 - 48.7 - 20 log10(d): -63 dBm at 1 m, -83 dBm at 10 m.
  EXPECT_NEAR(rf.RxPowerAtDistanceDbm(10), -83.0, 1e-9);
  EXPECT_NEAR(rf.RxPowerAtDistanceDbm(0.1), -63.0, 1e-9);  // clamped to 1 m
  EXPECT_TRUE(rf.Heard({0, 0, 0}, {10, 0, 0}));
  EXPECT_FALSE(rf.Heard({0, 0, 0}, {40, 0, 0}));  // -95 dBm < -94 + 6
  EXPECT_TRUE(rf.Disturbs({0, 0, 0}, {150, 0, 0}));   // -106.5 >= -104 - 6
  EXPECT_FALSE(rf.Disturbs({0, 0, 0}, {250, 0, 0}));  // -111 < -110
  EXPECT_FALSE(rf.Captures(-70, -100));  // capture off
  RfModel m;
  m.capture = true;
  const SiteRf cap(m, {}, {});
  EXPECT_TRUE(cap.Captures(-70, -86.5));
  EXPECT_FALSE(cap.Captures(-70, -85));
  EXPECT_NEAR(SumDbm({-80, -80}), -76.99, 0.01);
}

TEST(SiteRfTest, ValidateNamesTheProblem) {
  EXPECT_TRUE(Room().Validate().ok());
  SiteRf bad(RfModel{}, {RfWall{{1, 1}, {1, 1}}}, {});
  EXPECT_NE(std::string(bad.Validate().message()).find("walls[0]: zero length"), std::string::npos);
  SiteRf few(RfModel{}, {}, {RfObstacle{{{0, 0}, {1, 0}}, 0, 1, 1}});
  EXPECT_NE(std::string(few.Validate().message()).find("obstacles[0]: footprint needs 3..16"), std::string::npos);
}

TEST(SiteRfTest, StrongestAndWeakestBoundTheLinksBetweenTwoDiscs) {
  const SiteRf rf = Room();  // wall at x = 5 (y 0..10, 3 m), rack x 10..14, y 2..4 (4 m)
  const Eigen::Vector3d p(2, 5, 1), q(8, 5, 1);
  // The wall blocks every link between squares of half-side 1 around p and q: it counts.
  EXPECT_NEAR(rf.StrongestRxDbm(p, 1, q, 1), rf.RxPowerAtDistanceDbm(4) - 6, 1e-9);
  EXPECT_NEAR(rf.StrongestRxDbm(p, 0, q, 0), rf.RxPowerDbm(p, q), 1e-9);
  // Near its end (y = 9.5, squares reaching y = 11.5): some links pass beside it: it does not count.
  const Eigen::Vector3d pe(2, 9.5, 1), qe(8, 9.5, 1);
  EXPECT_TRUE(rf.LineOfSight(pe + Eigen::Vector3d(0, 2, 0), qe + Eigen::Vector3d(0, 2, 0)));
  EXPECT_NEAR(rf.StrongestRxDbm(pe, 2, qe, 2), rf.RxPowerAtDistanceDbm(2), 1e-9);
  EXPECT_NEAR(rf.WeakestRxDbm(pe, 2, qe, 2), rf.RxPowerAtDistanceDbm(10) - 6, 1e-9);
  // Sampled links between the discs lie between the two.
  for (const auto& [a, b] : {std::pair{p, q}, std::pair{pe, qe}, std::pair{Eigen::Vector3d(8, 3, 1), Eigen::Vector3d(16, 3.5, 2)}})
    for (double r : {0.5, 1.5})
      for (int i = -2; i <= 2; ++i)
        for (int j = -2; j <= 2; ++j) {
          const Eigen::Vector3d x = a + Eigen::Vector3d(r * i / 2, r * j / 2, 0);
          const Eigen::Vector3d y = b + Eigen::Vector3d(-r * j / 2, r * i / 2, 0);
          EXPECT_LE(rf.RxPowerDbm(x, y), rf.StrongestRxDbm(a, r, b, r) + 1e-9);
          EXPECT_GE(rf.RxPowerDbm(x, y), rf.WeakestRxDbm(a, r, b, r) - 1e-9);
        }
  const RfLink l = rf.Link({1, 3, 1}, {16, 3, 1});
  EXPECT_EQ(l.blockers, 2);
  EXPECT_DOUBLE_EQ(l.attenuation_db, 16.0);
  EXPECT_DOUBLE_EQ(l.rx_dbm, rf.RxPowerDbm({1, 3, 1}, {16, 3, 1}));
}

}  // namespace
}  // namespace uwb
