#include "daemon/ota/rollout_plan.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(RolloutPlan, WaveEndsAreCumulativeAndTheLastTakesTheRest) {
  auto w = ParseWaves("1,10%,100%");
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(WaveEnds(*w, 50), (std::vector<uint32_t>{1, 5, 50}));
  EXPECT_EQ(WaveEnds(*w, 5), (std::vector<uint32_t>{1, 5}));  // 10 % of 5 rounds up to 1: dropped
  EXPECT_EQ(WaveEnds(*w, 1), (std::vector<uint32_t>{1}));
  EXPECT_TRUE(WaveEnds(*w, 0).empty());
  auto two = ParseWaves("2, 5");
  EXPECT_EQ(WaveEnds(*two, 20), (std::vector<uint32_t>{2, 20}));
}

TEST(RolloutPlan, BadWavesAreNamed) {
  EXPECT_EQ(ParseWaves("").status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(ParseWaves("1,50%,20%").status().message()).find("waves[2] \"20%\""), std::string::npos);
  EXPECT_NE(std::string(ParseWaves("1,,2").status().message()).find("waves[1]"), std::string::npos);
  EXPECT_FALSE(ParseWaves("101%").ok());
  EXPECT_FALSE(ParseWaves("x").ok());
  EXPECT_EQ(WavesText(*ParseWaves("1,10%,100%")), "1,10%,100%");
}

TEST(RolloutPlan, TargetsResolveAgainstTheFleet) {
  std::vector<FleetBoard> fleet = {{1, "tag", "B1", "1.0.0", 0}, {2, "anchor", "B1", "1.0.0", 3},
                                   {3, "tag", "B2", "1.0.0", 0}, {4, "tag", "B1", "2.0.0", 0}};
  ImageInfo image{7, "2.0.0", "B1"};
  RolloutRequest q;
  q.image_id = 7;
  q.target = {RolloutTargetKind::kRole, "tag", {}};
  q.waves = "100%";
  auto p = PlanRollout(q, image, fleet);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_EQ(p->boards.size(), 2u);  // 1 to update, 4 skipped; 3 is other hardware
  EXPECT_EQ(p->boards[0].device_id, 1u);
  EXPECT_EQ(p->boards[1].state, BoardOtaState::kSkipped);
  EXPECT_NE(p->note.find("1 board(s) of another hardware"), std::string::npos);
  q.target = {RolloutTargetKind::kHardwareRevision, "B1", {}};
  EXPECT_EQ(PlanRollout(q, image, fleet)->boards.size(), 3u);
  q.target = {RolloutTargetKind::kBoards, "", {2}};
  auto a = PlanRollout(q, image, fleet);
  ASSERT_TRUE(a.ok());
  EXPECT_TRUE(a->boards[0].anchor);
  EXPECT_EQ(a->boards[0].site_id, 3);
  q.target = {RolloutTargetKind::kBoards, "", {3}};
  EXPECT_EQ(PlanRollout(q, image, fleet).status().code(), StatusCode::kInvalidArgument);
  q.target = {RolloutTargetKind::kRole, "gateway", {}};
  EXPECT_EQ(PlanRollout(q, image, fleet).status().code(), StatusCode::kInvalidArgument);
  q.target = {RolloutTargetKind::kHardwareRevision, "B9", {}};
  EXPECT_EQ(PlanRollout(q, image, fleet).status().code(), StatusCode::kFailedPrecondition);
  q.target = {RolloutTargetKind::kRole, "tag", {}};
  q.max_failure_ratio = 1.5;
  EXPECT_NE(std::string(PlanRollout(q, image, fleet).status().message()).find("max_failure_ratio"), std::string::npos);
  q.max_failure_ratio = 0.1;
  q.apply_not_before_ms = -1;
  EXPECT_NE(std::string(PlanRollout(q, image, fleet).status().message()).find("apply_not_before_ms: must be >= 0"),
            std::string::npos);
  q.apply_not_before_ms = 1'800'000'000'000;
  q.apply_delay_ms = 500;
  EXPECT_NE(std::string(PlanRollout(q, image, fleet).status().message()).find("not both"), std::string::npos);
  q.apply_delay_ms = 0;
  auto timed = PlanRollout(q, image, fleet);
  ASSERT_TRUE(timed.ok()) << timed.status().ToString();
  EXPECT_EQ(timed->rollout.apply_not_before_ms, 1'800'000'000'000);
}

}  // namespace
}  // namespace uwb
