#include "daemon/calibration/range_pairs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/ranging/range_bias.h"

namespace uwb::calibration {
namespace {

TEST(PoolPairs, RejectsBadSamplesNamingThem) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<RangeSample> s = {
      {1, 2, 5.0, -77.0, 1},
      {1, 2, nan, -77.0, 1},
      {2, 3, -0.2, -77.0, 1},
      {3, 3, 1.0, -77.0, 1},
      {1, 3, 4.0, -77.0, 0},
      {1, 3, 1e6, -77.0, 1},
  };
  const PairSet p = PoolPairs(s);
  ASSERT_EQ(p.rejected.size(), 5u);
  EXPECT_EQ(p.rejected[0].index, 1u);
  EXPECT_NE(p.rejected[0].reason.find("NaN"), std::string::npos);
  EXPECT_NE(p.rejected[0].reason.find("board 0x0000000000000001"), std::string::npos);
  EXPECT_NE(p.rejected[1].reason.find("negative"), std::string::npos);
  EXPECT_NE(p.rejected[2].reason.find("itself"), std::string::npos);
  EXPECT_NE(p.rejected[3].reason.find("rounds"), std::string::npos);
  EXPECT_NE(p.rejected[4].reason.find("limit"), std::string::npos);
  ASSERT_EQ(p.pairs.size(), 1u);
  EXPECT_EQ(p.pairs[0].samples, 1);
}

TEST(PoolPairs, CorrectsPowerBiasPoolsBothDirectionsAndDropsGlitches) {
  std::vector<RangeSample> s;
  for (int k = 0; k < 10; ++k) {
    const double rx = -65.0 - k;  // strong: negative bias
    s.push_back({k % 2 ? 4u : 7u, k % 2 ? 7u : 4u, 6.0 + PowerRangeBiasM(rx) + (k % 2 ? 0.01 : -0.01), rx, 1});
  }
  s.push_back({4, 7, 9.0, -70.0, 1});  // a glitch far from the median
  const PairSet p = PoolPairs(s);
  ASSERT_EQ(p.pairs.size(), 1u);
  EXPECT_EQ(p.pairs[0].a, 4u);
  EXPECT_EQ(p.pairs[0].b, 7u);
  EXPECT_EQ(p.pairs[0].samples, 10);
  EXPECT_EQ(p.pairs[0].glitches, 1);
  EXPECT_NEAR(p.pairs[0].range_m, 6.0, 1e-9);
  EXPECT_LT(p.pairs[0].power_bias_m, -0.05);
  EXPECT_NEAR(p.pairs[0].spread_m, 0.01 * std::sqrt(10.0 / 9.0), 1e-9);
  // sigma of the mean: spread^2 / 10 plus the model floor.
  PairOptions o;
  EXPECT_NEAR(p.pairs[0].sigma_m, std::sqrt(p.pairs[0].spread_m * p.pairs[0].spread_m / 10 + o.model_sigma_m * o.model_sigma_m), 1e-12);
}

TEST(PoolPairs, MissingPowerIsCountedNotCorrected) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const PairSet p = PoolPairs({{1, 2, 3.0, nan, 1}, {1, 2, 3.0, nan, 1}});
  ASSERT_EQ(p.pairs.size(), 1u);
  EXPECT_EQ(p.pairs[0].without_power, 2);
  EXPECT_DOUBLE_EQ(p.pairs[0].range_m, 3.0);
}

}  // namespace
}  // namespace uwb::calibration
