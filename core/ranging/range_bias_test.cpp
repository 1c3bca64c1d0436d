#include "core/ranging/range_bias.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb {
namespace {

TEST(RangeBiasTest, TablePoints) {
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-93.0), 0.08);
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-77.0), 0.0);
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-61.0), -0.11);
}

TEST(RangeBiasTest, InterpolatesLinearly) {
  EXPECT_NEAR(PowerRangeBiasM(-85.0), 0.04, 1e-12);
  EXPECT_NEAR(PowerRangeBiasM(-69.0), -0.055, 1e-12);
  EXPECT_NEAR(PowerRangeBiasM(-89.0), 0.06, 1e-12);
}

TEST(RangeBiasTest, ClampsOutsideTheTable) {
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-110.0), 0.08);
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-40.0), -0.11);
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(std::nan("")), 0.0);
  EXPECT_DOUBLE_EQ(PowerRangeBiasM(-INFINITY), 0.0);
}

TEST(RangeBiasTest, StrongerSignalMeansShorterMeasuredRange) {
  for (double p = -100.0; p < -50.0; p += 0.5) {
    EXPECT_GE(PowerRangeBiasM(p), PowerRangeBiasM(p + 0.5)) << p;
  }
}

TEST(RangeBiasTest, CorrectionSubtractsBias) {
  // Weak signal reads 8 cm long, strong signal reads 11 cm short.
  EXPECT_NEAR(CorrectRangeForPower(5.08, -93.0), 5.0, 1e-12);
  EXPECT_NEAR(CorrectRangeForPower(4.89, -61.0), 5.0, 1e-12);
  EXPECT_NEAR(CorrectRangeForPower(5.0, -77.0), 5.0, 1e-12);
}

}  // namespace
}  // namespace uwb
