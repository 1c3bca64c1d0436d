#include "daemon/estimation/cross_check.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(ComputeDiscrepancy, MahalanobisWithSummedCovariance) {
  const Matrix3 cov = Matrix3::Identity() * 0.01;  // 10 cm sigma each, sum: 0.02 m^2
  const Discrepancy d = ComputeDiscrepancy(Vector3(1, 2, 1), cov, Vector3(1.3, 2.4, 1), cov);
  ASSERT_TRUE(d.valid);
  EXPECT_NEAR(d.metres, 0.5, 1e-12);
  EXPECT_NEAR(d.normalised, 0.5 / std::sqrt(0.02), 1e-9);
  EXPECT_EQ(d.dimensions, 3);
}

TEST(ComputeDiscrepancy, AnisotropicCovarianceWeighsAxes) {
  Matrix3 wide_x = Matrix3::Identity() * 0.01;
  wide_x(0, 0) = 1.0;
  const Discrepancy along_x = ComputeDiscrepancy(Vector3(0.5, 0, 0), wide_x, Vector3::Zero(), Matrix3::Zero());
  const Discrepancy along_y = ComputeDiscrepancy(Vector3(0, 0.5, 0), wide_x, Vector3::Zero(), Matrix3::Zero());
  EXPECT_NEAR(along_x.normalised, 0.5, 1e-9);
  EXPECT_NEAR(along_y.normalised, 5.0, 1e-9);
}

TEST(ComputeDiscrepancy, FixedHeightUsesXyOnly) {
  Matrix3 cov = Matrix3::Zero();
  cov(0, 0) = cov(1, 1) = 0.04;
  const Discrepancy d = ComputeDiscrepancy(Vector3(0.2, 0, 1.0), cov, Vector3(0, 0, 1.2), cov);
  ASSERT_TRUE(d.valid);
  EXPECT_EQ(d.dimensions, 2);
  EXPECT_NEAR(d.normalised, 0.2 / std::sqrt(0.08), 1e-9);
}

TEST(ComputeDiscrepancy, SingularIsInvalid) {
  EXPECT_FALSE(ComputeDiscrepancy(Vector3(1, 0, 0), Matrix3::Zero(), Vector3::Zero(), Matrix3::Zero()).valid);
}

TEST(CrossCheck, HysteresisAndEvents) {
  CrossCheck c({.diverge_above = 4, .agree_below = 3, .enter_count = 3, .exit_count = 2,
                .no_data_after_ns = 1000});
  EXPECT_EQ(c.state(), CrossCheckState::kNoData);
  EXPECT_TRUE(c.OnComparison(1.0, 10));
  EXPECT_EQ(c.state(), CrossCheckState::kAgree);
  // Two outliers do not flip it; a value between the thresholds restarts the run.
  EXPECT_FALSE(c.OnComparison(9, 20));
  EXPECT_FALSE(c.OnComparison(9, 30));
  EXPECT_FALSE(c.OnComparison(3.5, 40));
  EXPECT_FALSE(c.OnComparison(9, 50));
  EXPECT_FALSE(c.OnComparison(9, 60));
  EXPECT_TRUE(c.OnComparison(9, 70));
  EXPECT_EQ(c.state(), CrossCheckState::kDiverged);
  EXPECT_EQ(c.diverged_since_ns(), 50);
  // Between thresholds keeps it diverged.
  EXPECT_FALSE(c.OnComparison(3.5, 80));
  EXPECT_FALSE(c.OnComparison(1, 90));
  EXPECT_TRUE(c.OnComparison(1, 100));
  EXPECT_EQ(c.state(), CrossCheckState::kAgree);
  EXPECT_FALSE(c.OnTick(900));
  EXPECT_TRUE(c.OnTick(1200));
  EXPECT_EQ(c.state(), CrossCheckState::kNoData);
  EXPECT_FALSE(c.OnTick(5000));
}

}  // namespace
}  // namespace uwb
