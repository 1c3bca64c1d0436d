#include "core/estimation/range_gate.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

constexpr int64_t kMs = 1000000;

TEST(RangeGate, TestRatio) {
  // innovation 0.7 m, variance 0.04 m^2, gate 3.5 sigma: 0.49 / (12.25 * 0.04) = 1.
  EXPECT_NEAR(GateTestRatio(Scalar(0.7), Scalar(0.04), Scalar(3.5)), 1.0, 1e-6);
  EXPECT_NEAR(GateTestRatio(Scalar(-0.35), Scalar(0.04), Scalar(3.5)), 0.25, 1e-6);
}

TEST(RangeGate, RecoveryWhenAWindowIsMostlyRejected) {
  GateState g;
  g.Start(0);
  g.OnRejected(100 * kMs);
  g.OnRejected(200 * kMs);
  EXPECT_FALSE(g.RecoveryArmed());  // only 2
  g.OnFused(300 * kMs);
  g.OnRejected(400 * kMs);
  EXPECT_TRUE(g.RecoveryArmed());   // 3 rejected > 1 fused
  EXPECT_EQ(g.last_fused_t_ns, 300 * kMs);
  EXPECT_FALSE(g.RecoveryDue(999 * kMs, Scalar(1.0)));  // window still open
  EXPECT_TRUE(g.RecoveryDue(1000 * kMs, Scalar(1.0)));
  EXPECT_FALSE(g.RecoveryArmed());  // next window starts empty
  EXPECT_EQ(g.window_start_t_ns, 1000 * kMs);
}

TEST(RangeGate, NoRecoveryWhileMostMeasurementsFuse) {
  GateState g;
  g.Start(0);
  for (int k = 1; k <= 50; ++k) {
    if (k % 3 == 0) {
      g.OnRejected(k * 20 * kMs);  // a third rejected (outliers, NLOS)
    } else {
      g.OnFused(k * 20 * kMs);
    }
    EXPECT_FALSE(g.RecoveryDue(k * 20 * kMs, Scalar(0.5))) << k;
  }
}

}  // namespace
}  // namespace uwb
