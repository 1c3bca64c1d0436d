// Propagation: the NLOS bias field (smooth, long-only, varying with position; per-link default).
#include "firmware/sim/propagation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace uwb::sim {
namespace {

Wall CrossWall(double corr_m) {  // along y at x = 3, between the anchor and the tag's line
  Wall w;
  w.a = {3, -20};
  w.b = {3, 20};
  w.height_m = 3;
  w.rf.bias_min_m = 0.2;
  w.rf.bias_max_m = 1.2;
  w.rf.bias_corr_m = corr_m;
  return w;
}

// The bias of anchor 2 at (0, 0, 2) as tag 1 walks along x = 6 at z = 0.2, in 5 mm steps.
std::vector<double> BiasAlongWalk(const Propagation& p) {
  std::vector<double> out;
  const Eigen::Vector3d anchor(0, 0, 2);
  for (double y = -8; y <= 8; y += 0.005) {
    const Link l = p.Evaluate(anchor, {6, y, 0.2}, 2, 1, 5);
    EXPECT_EQ(l.obstacles, 1);
    out.push_back(l.nlos_bias_m);
  }
  return out;
}

TEST(Propagation, NlosBiasFieldIsSmoothLongOnlyAndVariesWithPosition) {
  const Propagation p(ChannelParams{}, {CrossWall(1.0)}, {}, 5);
  const std::vector<double> b = BiasAlongWalk(p);
  const auto [lo, hi] = std::minmax_element(b.begin(), b.end());
  EXPECT_GE(*lo, 0.2);  // always long, never below bias_min_m
  EXPECT_LE(*hi, 1.2);
  EXPECT_GT(*hi - *lo, 0.25);  // it changes as the tag moves (the crossing point moves 8 m)
  double max_step = 0;
  for (size_t i = 1; i < b.size(); ++i) max_step = std::max(max_step, std::fabs(b[i] - b[i - 1]));
  // Smooth: 5 mm of walking moves the crossing point 2.5 mm; the field changes by a small
  // fraction of its range per millimetre (no jumps).
  EXPECT_LT(max_step, 0.01);
  // The same both ways (tag to anchor, anchor to tag), and deterministic.
  for (double y : {-3.0, 0.4, 2.5}) {
    EXPECT_EQ(p.Evaluate({0, 0, 2}, {6, y, 0.2}, 2, 1, 5).nlos_bias_m,
              p.Evaluate({6, y, 0.2}, {0, 0, 2}, 1, 2, 5).nlos_bias_m);
  }
  EXPECT_EQ(BiasAlongWalk(Propagation(ChannelParams{}, {CrossWall(1.0)}, {}, 5)), b);
  // Another seed, another field.
  EXPECT_NE(BiasAlongWalk(Propagation(ChannelParams{}, {CrossWall(1.0)}, {}, 6)), b);
}

TEST(Propagation, NlosBiasWithoutCorrelationLengthIsOnePerLink) {
  const Propagation p(ChannelParams{}, {CrossWall(0.0)}, {}, 5);
  const std::vector<double> b = BiasAlongWalk(p);
  for (double v : b) EXPECT_EQ(v, b.front());
  EXPECT_GE(b.front(), 0.2);
  EXPECT_LE(b.front(), 1.2);
  // A different link through the same wall draws its own.
  EXPECT_NE(p.Evaluate({0, 0, 2}, {6, 0, 0.2}, 3, 1, 5).nlos_bias_m, b.front());
}

TEST(Propagation, BoxBiasFieldFollowsTheChord) {
  Box box;
  box.min = {2.5, -20, 0};
  box.max = {3.5, 20, 1.5};
  box.rf.bias_min_m = 0.1;
  box.rf.bias_max_m = 0.6;
  box.rf.bias_corr_m = 0.5;
  const Propagation p(ChannelParams{}, {}, {box}, 9);
  double lo = 1e9, hi = -1e9, prev = -1, max_step = 0;
  for (double y = -5; y <= 5; y += 0.005) {
    const Link l = p.Evaluate({0, 0, 1}, {6, y, 0.2}, 2, 1, 5);
    ASSERT_EQ(l.obstacles, 1);
    lo = std::min(lo, l.nlos_bias_m);
    hi = std::max(hi, l.nlos_bias_m);
    if (prev >= 0) max_step = std::max(max_step, std::fabs(l.nlos_bias_m - prev));
    prev = l.nlos_bias_m;
  }
  EXPECT_GE(lo, 0.1);
  EXPECT_LE(hi, 0.6);
  EXPECT_GT(hi - lo, 0.15);
  EXPECT_LT(max_step, 0.01);
}

// Across seeds the field's value at a point is about uniform in [0, 1].
TEST(Propagation, SmoothFieldIsAboutUniform) {
  int quarter[4] = {0, 0, 0, 0};
  double sum = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double v = SmoothField01(Mix64(uint64_t(i)), {0.3 * i, -0.7 * i, 0.1}, 1.0);
    ASSERT_GE(v, 0.0);
    ASSERT_LE(v, 1.0);
    sum += v;
    ++quarter[std::min(3, int(v * 4))];
  }
  EXPECT_NEAR(sum / n, 0.5, 0.03);
  for (int q : quarter) EXPECT_NEAR(double(q) / n, 0.25, 0.04);
}

}  // namespace
}  // namespace uwb::sim
