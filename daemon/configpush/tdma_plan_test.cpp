#include "daemon/configpush/tdma_plan.h"

#include <gtest/gtest.h>

#include "firmware/app/tdma.h"

namespace uwb {
namespace {

TdmaInput In(uint32_t anchors, uint32_t tags = 1, double rate = 10, uint32_t min_slot = 2000,
             TdmaMethod method = TdmaMethod::kOneToManyDsTwr) {
  TdmaInput in;
  in.anchor_count = anchors;
  in.tag_count = tags;
  in.target_rate_hz = rate;
  in.min_slot_us = min_slot;
  in.method = method;
  return in;
}

TEST(TdmaPlan, AirtimeOfQorvoExampleFrame) {
  // 128 + 8 symbols of ~1.02 us, PHR ~25 us, 20 bytes at 6.8 Mb/s ~27 us.
  EXPECT_NEAR(FrameAirtimeUs(TdmaPhy{}), 190.0, 10.0);
  TdmaPhy slow{1024, 64, true, false};
  EXPECT_GT(FrameAirtimeUs(slow), 1200.0);
}

TEST(TdmaPlan, OneTagAtTargetRate) {
  const TdmaPlan p = PlanTdma(In(5, 1, 10));
  EXPECT_EQ(p.slot_count, 1u);
  EXPECT_GE(p.slot_length_us, 2000u);
  EXPECT_EQ(p.superframe_period_us, 100000u);
  EXPECT_DOUBLE_EQ(p.achieved_rate_hz, 10.0);
}

TEST(TdmaPlan, SlotsGrowWithAnchorsAndMethod) {
  const TdmaPlan few = PlanTdma(In(4, 1, 10, 500));
  const TdmaPlan many = PlanTdma(In(16, 1, 10, 500));
  const TdmaPlan ds = PlanTdma(In(16, 1, 10, 500, TdmaMethod::kDsTwr));
  EXPECT_LT(few.slot_length_us, many.slot_length_us);
  EXPECT_LT(many.slot_length_us, ds.slot_length_us);
  EXPECT_EQ(many.slot_length_us % 100, 0u);
}

TEST(TdmaPlan, OneToManySlotIsTheFirmwaresRoundPlusTheGuard) {
  // 200 + 400 + 300 + 5 * 250 = 2150 us for six anchors, + 300 us guard -> 2500 us; the board then
  // fits at least those six anchors in it.
  const TdmaPlan p = PlanTdma(In(6, 1, 10, 500));
  EXPECT_EQ(p.slot_length_us, 2500u);
  EXPECT_GE(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, p.slot_length_us), 6u);
  // A PHY whose frames outlast the reply delays is planned by its airtime.
  TdmaInput slow = In(6, 1, 10, 500);
  slow.phy = TdmaPhy{1024, 64, true, false};
  EXPECT_GT(PlanTdma(slow).slot_length_us, 8 * 1200u);
}

TEST(TdmaPlan, ManyTagsStretchTheSuperframeAndSlotsNeverOverlap) {
  const TdmaPlan p = PlanTdma(In(8, 100, 10));
  EXPECT_EQ(p.slot_count, 100u);
  EXPECT_GE(p.superframe_period_us, p.slot_count * p.slot_length_us);
  EXPECT_LT(p.achieved_rate_hz, 10.0);
  const TdmaPlan huge = PlanTdma(In(8, 10000, 10));
  EXPECT_EQ(huge.superframe_period_us, 10'000'000u);
  EXPECT_LE(uint64_t(huge.slot_count) * huge.slot_length_us, huge.superframe_period_us);
  EXPECT_GE(huge.slot_length_us, 500u);
}

}  // namespace
}  // namespace uwb
