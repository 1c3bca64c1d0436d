#include "daemon/configpush/tdma_plan.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(TdmaPlan, AirtimeOfQorvoExampleFrame) {
  // 128 + 8 symbols of ~1.02 us, PHR ~25 us, 20 bytes at 6.8 Mb/s ~27 us.
  EXPECT_NEAR(FrameAirtimeUs(TdmaPhy{}), 190.0, 10.0);
  TdmaPhy slow{1024, 64, true, false};
  EXPECT_GT(FrameAirtimeUs(slow), 1200.0);
}

TEST(TdmaPlan, OneTagAtTargetRate) {
  const TdmaPlan p = PlanTdma({.anchor_count = 5, .tag_count = 1, .target_rate_hz = 10});
  EXPECT_EQ(p.slot_count, 1u);
  EXPECT_GE(p.slot_length_us, 2000u);
  EXPECT_EQ(p.superframe_period_us, 100000u);
  EXPECT_DOUBLE_EQ(p.achieved_rate_hz, 10.0);
}

TEST(TdmaPlan, SlotsGrowWithAnchorsAndMethod) {
  const TdmaPlan few = PlanTdma({.anchor_count = 4, .min_slot_us = 500});
  const TdmaPlan many = PlanTdma({.anchor_count = 16, .min_slot_us = 500});
  const TdmaPlan ds = PlanTdma({.method = TdmaMethod::kDsTwr, .anchor_count = 16, .min_slot_us = 500});
  EXPECT_LT(few.slot_length_us, many.slot_length_us);
  EXPECT_LT(many.slot_length_us, ds.slot_length_us);
  EXPECT_EQ(many.slot_length_us % 100, 0u);
}

TEST(TdmaPlan, ManyTagsStretchTheSuperframeAndSlotsNeverOverlap) {
  const TdmaPlan p = PlanTdma({.anchor_count = 8, .tag_count = 100, .target_rate_hz = 10});
  EXPECT_EQ(p.slot_count, 100u);
  EXPECT_GE(p.superframe_period_us, p.slot_count * p.slot_length_us);
  EXPECT_LT(p.achieved_rate_hz, 10.0);
  const TdmaPlan huge = PlanTdma({.anchor_count = 8, .tag_count = 10000, .target_rate_hz = 10});
  EXPECT_EQ(huge.superframe_period_us, 10'000'000u);
  EXPECT_LE(uint64_t(huge.slot_count) * huge.slot_length_us, huge.superframe_period_us);
  EXPECT_GE(huge.slot_length_us, 500u);
}

}  // namespace
}  // namespace uwb
