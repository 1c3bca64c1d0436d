// AddCalibrationPlan (issue 13): the calibration window of a run in the site-wide plan and under
// per-tag scheduling, checked against the board firmware's own config check (BoardAcceptance).
#include "daemon/configpush/calibration_plan.h"

#include <gtest/gtest.h>

#include <vector>

#include "daemon/configpush/board_acceptance.h"

namespace uwb {
namespace {

std::vector<ConfigAnchor> Anchors(int n) {
  std::vector<ConfigAnchor> out;
  for (int i = 0; i < n; ++i) out.push_back(ConfigAnchor{uint16_t(0x10 + i), 2.0 * i, double(i % 2) * 8, 2.5, 16385, 0});
  return out;
}

SiteSettings PerTag(double rate_hz) {
  SiteSettings s;
  s.rate_hz = rate_hz;
  s.scheduling.per_tag = true;
  s.scheduling.max_anchors = 4;
  return s;
}

TEST(CalibrationPlan, SiteWideWindowFollowsTheTagSlots) {
  SiteSettings s;
  const std::vector<ConfigAnchor> a = Anchors(5);
  v1::ConfigPush push = BuildSiteConfig(s, a, 3, SiteBounds{});
  const uint32_t tag_end = push.schedule().slot_count() * push.schedule().slot_length_us();
  auto info = AddCalibrationPlan(CalibrationPlanRequest{}, &push);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->first_slot_start_us, tag_end);
  EXPECT_EQ(info->tag_slots, 0u);
  EXPECT_LE(info->first_slot_start_us + info->initiators * info->slot_length_us, info->superframe_period_us);
  EXPECT_TRUE(BoardAcceptance(ForDevice(push, 7, 1)).ok()) << BoardAcceptance(ForDevice(push, 7, 1)).ToString();
}

TEST(CalibrationPlan, PerTagWindowTakesTheEndOfTheSuperframeAndTheFrameLosesThoseSlots) {
  const std::vector<ConfigAnchor> a = Anchors(5);
  SchedulerFrame frame;
  v1::ConfigPush push = BuildSiteConfig(PerTag(10), a, 20, SiteBounds{}, nullptr, &frame);
  ASSERT_GT(push.schedule().frame_divider(), 0u);
  const SchedulerFrame normal = frame;
  CalibrationPlanRequest r;
  r.tags = 20;  // 200 Hz asked: the cut superframe has room for it, a stretched one would cap every tag
  auto info = AddCalibrationPlan(r, &push, &frame);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  const uint32_t window = info->initiators * info->slot_length_us;
  EXPECT_EQ(info->initiators, 5u);
  // 10 Hz: the 100 ms superframe keeps its length; the window is its end.
  EXPECT_EQ(info->superframe_period_us, normal.superframe_period_us);
  EXPECT_EQ(frame.superframe_period_us, normal.superframe_period_us);
  EXPECT_EQ(info->first_slot_start_us, frame.slot_count * frame.slot_length_us) << "starts at a frame slot boundary";
  EXPECT_LE(info->first_slot_start_us + window, info->superframe_period_us);
  // Not one whole frame slot more than the window needs is taken from the tags.
  EXPECT_GT(info->first_slot_start_us + frame.slot_length_us + window, info->superframe_period_us);
  EXPECT_LT(frame.slot_count, normal.slot_count);
  EXPECT_EQ(frame.reserved_slots, normal.reserved_slots);
  EXPECT_EQ(info->tag_slots, frame.slot_count - frame.reserved_slots);
  EXPECT_EQ(info->tag_slots_normal, normal.slot_count - normal.reserved_slots);
  EXPECT_GT(info->tag_slots, 0u);
  // The discovery layout of the push ends before the window too, and the board takes the push.
  EXPECT_LE(push.schedule().slot_count() * push.schedule().slot_length_us(), info->first_slot_start_us);
  EXPECT_EQ(push.calibration().first_slot_start_us(), info->first_slot_start_us);
  EXPECT_TRUE(BoardAcceptance(ForDevice(push, 7, 1)).ok()) << BoardAcceptance(ForDevice(push, 7, 1)).ToString();
}

TEST(CalibrationPlan, PerTagStretchesTheSuperframeWhenTheWindowLeavesNoTagSlot) {
  // 24 anchors at 50 Hz: 24 slots of 12 peers are far longer than the 20 ms superframe.
  const std::vector<ConfigAnchor> a = Anchors(24);
  SchedulerFrame frame;
  v1::ConfigPush push = BuildSiteConfig(PerTag(50), a, 10, SiteBounds{}, nullptr, &frame);
  const SchedulerFrame normal = frame;
  CalibrationPlanRequest r;
  r.tags = 10;
  auto info = AddCalibrationPlan(r, &push, &frame);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  const uint32_t window = info->initiators * info->slot_length_us;
  EXPECT_EQ(frame.slot_count, normal.slot_count) << "every tag slot kept";
  EXPECT_EQ(info->first_slot_start_us, normal.slot_count * normal.slot_length_us);
  EXPECT_GT(info->superframe_period_us, normal.superframe_period_us);
  EXPECT_EQ(frame.superframe_period_us, info->superframe_period_us);
  EXPECT_EQ(push.schedule().superframe_period_us(), info->superframe_period_us);
  EXPECT_LE(info->first_slot_start_us + window, info->superframe_period_us);
  EXPECT_EQ(info->superframe_period_us % 1000, 0u);
  EXPECT_TRUE(BoardAcceptance(ForDevice(push, 7, 1)).ok()) << BoardAcceptance(ForDevice(push, 7, 1)).ToString();
}

TEST(CalibrationPlan, PerTagStretchesWhenManyTagsWouldLoseMoreToTheCut) {
  // 8 anchors at 10 Hz: the window is nearly the whole 100 ms superframe; with one tag the cut
  // still gives it its 10 Hz, with 60 the stretched superframe serves them more.
  const std::vector<ConfigAnchor> a = Anchors(8);
  for (uint32_t tags : {1u, 60u}) {
    SchedulerFrame frame;
    v1::ConfigPush push = BuildSiteConfig(PerTag(10), a, tags, SiteBounds{}, nullptr, &frame);
    const SchedulerFrame normal = frame;
    CalibrationPlanRequest r;
    r.tags = tags;
    auto info = AddCalibrationPlan(r, &push, &frame);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    if (tags == 1) {
      EXPECT_EQ(info->superframe_period_us, normal.superframe_period_us);
      EXPECT_GE(info->tag_slots, 1u);
    } else {
      EXPECT_GT(info->superframe_period_us, normal.superframe_period_us);
      EXPECT_EQ(info->tag_slots, info->tag_slots_normal);
    }
    EXPECT_TRUE(BoardAcceptance(ForDevice(push, 7, 0)).ok()) << BoardAcceptance(ForDevice(push, 7, 0)).ToString();
  }
}

TEST(CalibrationPlan, PerTagWithoutTheFrameIsRefusedAndNothingChanges) {
  const std::vector<ConfigAnchor> a = Anchors(5);
  v1::ConfigPush push = BuildSiteConfig(PerTag(10), a, 20, SiteBounds{});
  const std::string before = push.SerializeAsString();
  auto info = AddCalibrationPlan(CalibrationPlanRequest{}, &push, nullptr);
  ASSERT_FALSE(info.ok());
  EXPECT_NE(std::string(info.status().message()).find("scheduler frame"), std::string::npos) << info.status().message();
  EXPECT_EQ(push.SerializeAsString(), before);
}

TEST(CalibrationPlan, BadRequestsAreRefusedByName) {
  const std::vector<ConfigAnchor> a = Anchors(5);
  SchedulerFrame frame;
  v1::ConfigPush push = BuildSiteConfig(PerTag(10), a, 20, SiteBounds{}, nullptr, &frame);
  const SchedulerFrame normal = frame;
  CalibrationPlanRequest r;
  r.initiators = {0x99};
  auto info = AddCalibrationPlan(r, &push, &frame);
  ASSERT_FALSE(info.ok());
  EXPECT_NE(std::string(info.status().message()).find("anchor 153"), std::string::npos) << info.status().message();
  EXPECT_EQ(frame.slot_count, normal.slot_count) << "the frame is changed only when OK";
  r.initiators = {};
  r.rounds = 0;
  EXPECT_FALSE(AddCalibrationPlan(r, &push, &frame).ok());
}

}  // namespace
}  // namespace uwb
