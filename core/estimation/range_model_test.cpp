#include "core/estimation/range_model.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(RangeModel, RangeAndUnitGradient) {
  const RangePrediction p = PredictRange(Vector3(3, 4, 0), Vector3::Zero());
  EXPECT_NEAR(p.range_m, 5, 1e-6);
  ASSERT_TRUE(p.jacobian_valid);
  EXPECT_NEAR(p.gradient.x(), 0.6, 1e-6);
  EXPECT_NEAR(p.gradient.y(), 0.8, 1e-6);
  EXPECT_NEAR(p.gradient.z(), 0.0, 1e-6);
}

TEST(RangeModel, GradientMatchesFiniteDifference) {
  const Vector3 a(0.81, 3.63, 3.01), x(4.2, 1.7, 0.3);
  const RangePrediction p = PredictRange(x, a);
  const Scalar h = Scalar(1e-3);
  for (int i = 0; i < 3; ++i) {
    Vector3 xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const Scalar fd = (PredictRange(xp, a).range_m - PredictRange(xm, a).range_m) / (2 * h);
    EXPECT_NEAR(p.gradient[i], fd, 1e-3) << i;
  }
}

TEST(RangeModel, TagOnAnchorGivesNoNaN) {
  const Vector3 a(1, 2, 3);
  const RangePrediction on = PredictRange(a, a);
  EXPECT_EQ(on.range_m, 0);
  EXPECT_FALSE(on.jacobian_valid);
  EXPECT_TRUE(on.gradient.allFinite());
  EXPECT_EQ(on.gradient, Vector3::Zero());
  const RangePrediction near = PredictRange(a + Vector3(Scalar(1e-4), 0, 0), a);
  EXPECT_FALSE(near.jacobian_valid);
  const RangePrediction ok = PredictRange(a + Vector3(0, Scalar(0.01), 0), a);
  EXPECT_TRUE(ok.jacobian_valid);
  EXPECT_NEAR(ok.gradient.norm(), 1, 1e-5);
}

}  // namespace
}  // namespace uwb
