#include "core/estimation/range_gate.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(RangeGate, TestRatio) {
  // innovation 0.7 m, variance 0.04 m^2, gate 3.5 sigma: 0.49 / (12.25 * 0.04) = 1.
  EXPECT_NEAR(GateTestRatio(Scalar(0.7), Scalar(0.04), Scalar(3.5)), 1.0, 1e-6);
  EXPECT_NEAR(GateTestRatio(Scalar(-0.35), Scalar(0.04), Scalar(3.5)), 0.25, 1e-6);
}

TEST(RangeGate, RecoveryNeedsBothDurationAndCount) {
  GateState g;
  g.Start(0);
  const int64_t ms = 1000000;
  g.OnRejected(100 * ms);
  g.OnRejected(200 * ms);
  EXPECT_FALSE(g.RecoveryArmed());
  EXPECT_FALSE(g.RecoveryDue(5000 * ms, Scalar(1.0)));  // only 2 rejections
  g.OnRejected(300 * ms);
  EXPECT_TRUE(g.RecoveryArmed());
  EXPECT_FALSE(g.RecoveryDue(1099 * ms, Scalar(1.0)));  // run started at 100 ms
  EXPECT_TRUE(g.RecoveryDue(1100 * ms, Scalar(1.0)));
  g.OnFused(1200 * ms);
  EXPECT_FALSE(g.RecoveryArmed());
  EXPECT_EQ(g.last_fused_t_ns, 1200 * ms);
  g.OnRejected(1300 * ms);
  EXPECT_EQ(g.rejection_run_start_t_ns, 1300 * ms);
}

}  // namespace
}  // namespace uwb
