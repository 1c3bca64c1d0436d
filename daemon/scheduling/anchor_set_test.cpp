// AnchorSetSelector: link budget, answers with retry, hysteresis, discovery, geometry.
#include "daemon/scheduling/anchor_set.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace uwb {
namespace {

bool Has(const std::vector<uint16_t>& v, uint16_t id) { return std::find(v.begin(), v.end(), id) != v.end(); }

// A 20 x 20 m room, anchors at 3 m on the corners and mid-walls (ids 1..8).
std::vector<PlannedAnchor> RoomAnchors() {
  return {{1, {0, 0, 3}},  {2, {10, 0, 3}},  {3, {20, 0, 3}},  {4, {20, 10, 3}},
          {5, {20, 20, 3}}, {6, {10, 20, 3}}, {7, {0, 20, 3}},  {8, {0, 10, 3}}};
}

AnchorSetSettings TwoD() {
  AnchorSetSettings s;
  s.two_d = true;
  return s;
}

TEST(AnchorSetTest, StrongWallExcludesAnAnchor) {
  // A 4 m high 30 dB wall shields anchor 4 (20, 10) from a tag at (15, 10).
  const RfWall wall{{18, 6}, {18, 14}, 4.0, 30.0};
  const AnchorSetSelector open(SiteRf(RfModel{}, {}, {}), RoomAnchors(), TwoD());
  const AnchorSetSelector walled(SiteRf(RfModel{}, {wall}, {}), RoomAnchors(), TwoD());
  AnchorSetState s1, s2;
  const Eigen::Vector3d tag(15, 10, 1);
  const AnchorSetChoice a = open.Choose(tag, 0.1, {}, &s1, 0);
  const AnchorSetChoice b = walled.Choose(tag, 0.1, {}, &s2, 0);
  EXPECT_TRUE(Has(a.anchors, 4)) << "the nearest anchor is used without the wall";
  EXPECT_FALSE(Has(b.anchors, 4));
  EXPECT_GE(b.anchors.size(), 4u);
  EXPECT_TRUE(b.changed);
}

TEST(AnchorSetTest, LineOfSightPreferredOverAWeakWall) {
  // A 3 dB wall: anchor 4 is still Heard but NLOS; there are enough LOS anchors, so it is not used.
  const RfWall wall{{18, 6}, {18, 14}, 4.0, 3.0};
  const AnchorSetSelector sel(SiteRf(RfModel{}, {wall}, {}), RoomAnchors(), TwoD());
  ASSERT_TRUE(sel.rf().Heard({20, 10, 3}, {15, 10, 1}));
  AnchorSetState st;
  const AnchorSetChoice c = sel.Choose({15, 10, 1}, 0.1, {}, &st, 0);
  EXPECT_FALSE(Has(c.anchors, 4));
  EXPECT_GE(c.anchors.size(), 4u);
}

TEST(AnchorSetTest, AnAnchorBeyondTheModelsRangeThatAnswersIsACandidate) {
  // Three anchors near the tag, a fourth 25 m away (-91 dBm: below Heard's -88 dBm).
  const std::vector<PlannedAnchor> anchors = {{1, {0, 0, 3}}, {2, {10, 0, 3}}, {3, {5, 8, 3}}, {4, {30, 3, 3}}};
  const AnchorSetSelector sel(SiteRf{}, anchors, TwoD());
  const Eigen::Vector3d tag(5, 3, 1);
  ASSERT_FALSE(sel.rf().Heard(anchors[3].position, tag));
  AnchorSetState st;
  EXPECT_FALSE(Has(sel.Choose(tag, 0.1, {}, &st, 0).anchors, 4));
  // It answered 9 of 10 polls: the set below min_anchors takes it.
  const std::vector<AnchorAnswerStats> stats = {{4, 10, 9}};
  const AnchorSetChoice c = sel.Choose(tag, 0.1, stats, &st, 1);
  EXPECT_TRUE(Has(c.anchors, 4));
  EXPECT_EQ(c.anchors.size(), 4u);
  // Too few polls for a verdict: not yet.
  AnchorSetState fresh;
  const std::vector<AnchorAnswerStats> few = {{4, 3, 3}};
  EXPECT_FALSE(Has(sel.Choose(tag, 0.1, few, &fresh, 0).anchors, 4));
}

TEST(AnchorSetTest, SilentAnchorDroppedAndRetriedAfterRetryAfter) {
  // Only anchors 1, 3, 5, 7 (the corners): the set is all four.
  const std::vector<PlannedAnchor> corners = {{1, {0, 0, 3}}, {3, {20, 0, 3}}, {5, {20, 20, 3}}, {7, {0, 20, 3}}};
  AnchorSetSettings set = TwoD();
  set.retry_after_s = 10;
  const AnchorSetSelector sel(SiteRf{}, corners, set);
  AnchorSetState st;
  const Eigen::Vector3d tag(10, 10, 1);
  ASSERT_EQ(sel.Choose(tag, 0.1, {}, &st, 0).anchors.size(), 4u);
  // Anchor 5 was polled 10 times and never answered.
  std::vector<AnchorAnswerStats> stats = {{1, 10, 10}, {3, 10, 10}, {5, 10, 0}, {7, 10, 9}};
  AnchorSetChoice c = sel.Choose(tag, 0.1, stats, &st, 1);
  EXPECT_FALSE(Has(c.anchors, 5));
  EXPECT_EQ(c.anchors.size(), 3u);
  EXPECT_TRUE(c.changed);
  EXPECT_EQ(c.reason, "anchor 5 stopped answering");
  // Before retry_after_s it stays out, even with no new counts.
  c = sel.Choose(tag, 0.1, stats, &st, 10.9);
  EXPECT_FALSE(Has(c.anchors, 5));
  // After retry_after_s it is probed again: back in the set although the old misses are still counted.
  c = sel.Choose(tag, 0.1, stats, &st, 11.0);
  EXPECT_TRUE(Has(c.anchors, 5));
  EXPECT_TRUE(c.changed);
  // The probe counts only new polls: 5 more without an answer refuse it again...
  stats[2] = {5, 15, 0};
  c = sel.Choose(tag, 0.1, stats, &st, 12.0);
  EXPECT_FALSE(Has(c.anchors, 5));
  // ...and after the next retry, 5 new answers out of 5 keep it (the old 15 misses do not count).
  c = sel.Choose(tag, 0.1, stats, &st, 22.0);
  ASSERT_TRUE(Has(c.anchors, 5));
  stats[2] = {5, 20, 5};
  c = sel.Choose(tag, 0.1, stats, &st, 23.0);
  EXPECT_TRUE(Has(c.anchors, 5));
  c = sel.Choose(tag, 0.1, stats, &st, 24.0);
  EXPECT_TRUE(Has(c.anchors, 5));
}

// A corridor 64 x 10 m with anchors every 8 m on both long walls.
std::vector<PlannedAnchor> CorridorAnchors() {
  std::vector<PlannedAnchor> a;
  uint16_t id = 100;
  for (int x = 0; x <= 64; x += 8) {
    a.push_back({id++, {double(x), 0, 3}});
    a.push_back({id++, {double(x), 10, 3}});
  }
  return a;
}

TEST(AnchorSetTest, HysteresisNoFlapOnABoundaryButAClearMoveSwitches) {
  AnchorSetSettings set = TwoD();
  set.max_range_m = 20;
  // Without hysteresis, find a boundary: the point where a tag stepping 0.6 m back and forth every
  // 2 s changes set most often.
  AnchorSetSettings none = set;
  none.switch_gain = 0;
  none.min_dwell_s = 0;
  const AnchorSetSelector raw(SiteRf{}, CorridorAnchors(), none);
  auto flaps = [](const AnchorSetSelector& sel, double x, double step_s) {
    AnchorSetState st;
    int changes = 0;
    for (int i = 0; i < 20; ++i)
      changes += sel.Choose({x + (i % 2 ? 0.6 : 0.0), 5, 1}, 0.1, {}, &st, step_s * i).changed ? 1 : 0;
    return changes;
  };
  double boundary = -1;
  int most = 0;
  for (double x = 20; x < 44; x += 0.1) {
    const int n = flaps(raw, x, 2.0);
    if (n > most) most = n, boundary = x;
  }
  ASSERT_GE(most, 10) << "no set boundary in the corridor";
  const AnchorSetSelector sel(SiteRf{}, CorridorAnchors(), set);
  EXPECT_EQ(flaps(sel, boundary, 2.0), 1) << "only the first choice";
  AnchorSetState st;
  for (int i = 0; i < 20; ++i) sel.Choose({boundary + (i % 2 ? 0.6 : 0.0), 5, 1}, 0.1, {}, &st, 2.0 * i);
  // A clear move (25 m along the corridor): every anchor of the old set is out of range or far worse.
  const std::vector<uint16_t> before = st.anchors;
  AnchorSetChoice c = sel.Choose({boundary + 25, 5, 1}, 0.1, {}, &st, 50);
  EXPECT_TRUE(c.changed);
  EXPECT_NE(c.anchors, before);
  // Min dwell alone (no switch gain): alternating every 1 s for 20 s, the set changes at most once
  // per min_dwell_s = 5 s.
  AnchorSetSettings dwell = none;
  dwell.min_dwell_s = 5;
  const AnchorSetSelector dsel(SiteRf{}, CorridorAnchors(), dwell);
  const int changes = flaps(dsel, boundary, 1.0);
  EXPECT_GE(changes, 2);
  EXPECT_LE(changes, 5);
}

TEST(AnchorSetTest, DiscoveryWithoutAnswersIsTheSiteTable) {
  const AnchorSetSelector sel(SiteRf{}, RoomAnchors(), TwoD());
  AnchorSetState st;
  AnchorSetChoice c = sel.ChooseDiscovery({}, &st, 0);
  EXPECT_TRUE(c.anchors.empty());
  EXPECT_EQ(c.score, 0);
  // Polled, no answer, counts as none answered.
  const std::vector<AnchorAnswerStats> silent = {{1, 5, 0}, {2, 5, 0}};
  c = sel.ChooseDiscovery(silent, &st, 1);
  EXPECT_TRUE(c.anchors.empty());
  // Anchors 3 and 4 answered: they come first, then their nearest neighbours, up to max_anchors.
  const std::vector<AnchorAnswerStats> heard = {{3, 5, 2}, {4, 5, 5}};
  c = sel.ChooseDiscovery(heard, &st, 2);
  ASSERT_EQ(c.anchors.size(), sel.settings().max_anchors);
  EXPECT_EQ(c.anchors[0], 4);
  EXPECT_EQ(c.anchors[1], 3);
  EXPECT_TRUE(Has(c.anchors, 2));  // 10 m from anchor 3
  EXPECT_TRUE(Has(c.anchors, 5));  // 10 m from anchor 4
  EXPECT_TRUE(c.changed);
  // An invalid position falls back to discovery.
  c = sel.Choose({NAN, 0, 0}, 1, heard, &st, 3);
  EXPECT_EQ(c.anchors[0], 4);
}

TEST(AnchorSetTest, GoodGeometryNotCollinearNeighbours) {
  // Four anchors on a line 6 m from the tag (nearest, so the strongest), three more around it
  // 12-13 m away (all Heard: < 17.8 m).
  const std::vector<PlannedAnchor> anchors = {{1, {8.5, 0, 3}},  {2, {9.5, 0, 3}},  {3, {10.5, 0, 3}}, {4, {11.5, 0, 3}},
                                              {5, {-2, 12, 3}}, {6, {22, 12, 3}}, {7, {10, 18, 3}}};
  AnchorSetSettings set = TwoD();
  set.min_anchors = 4;
  set.max_anchors = 4;
  const AnchorSetSelector sel(SiteRf{}, anchors, set);
  AnchorSetState st;
  const AnchorSetChoice c = sel.Choose({10, 6, 1}, 0.1, {}, &st, 0);
  ASSERT_EQ(c.anchors.size(), 4u);
  int collinear = 0;
  for (uint16_t id : c.anchors) collinear += id <= 4 ? 1 : 0;
  EXPECT_LT(collinear, 4);
  // The collinear four, for comparison: their HDOP from the tag is much worse.
  const Eigen::Vector3d tag(10, 6, 1);
  Eigen::Matrix2d j = Eigen::Matrix2d::Zero();
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d u = (anchors[i].position - tag).normalized().head<2>();  // as the selector
    j += u * u.transpose();
  }
  const double collinear_dop = std::sqrt(j.inverse().trace());
  EXPECT_LT(c.dop, 0.6 * collinear_dop);
  EXPECT_LT(c.dop, 1.5);
  EXPECT_GT(c.score, 0);
}

}  // namespace
}  // namespace uwb
