// PlanInputsFromScenario: the scenario's floor, walls, boxes, channel and [plan] reach the planner.
#include "sdk/uwbctl/plan/plan_inputs.h"

#include <gtest/gtest.h>

#include <cmath>

namespace uwb {
namespace {

sim::Scenario Parse(const std::string& text) {
  sim::ScenarioOrError r = sim::ParseScenario(text, "t.toml");
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().ToString());
  return r.scenario();
}

TEST(PlanInputsTest, MapsWallsBoxesChannelAndPlan) {
  const sim::Scenario s = Parse(R"([site]
size_m = [40.0, 30.0, 8.0]
[[walls]]
from = [0.0, 4.0]
to = [4.0, 4.0]
height_m = 3.0
attenuation_db = 7.0
[[obstacles]]
min = [5.0, 6.0, 0.0]
max = [35.0, 8.0, 4.0]
attenuation_db = 10.0
[phy]
channel = 9
[channel]
path_loss_exponent = 1.8
[plan]
mounting_height_m = 6.0
obstacle_faces = true
max_hdop = 1.2
planning_margin_db = 3.0
)");
  const Result<PlanInputs> in = PlanInputsFromScenario(s);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  ASSERT_EQ(in->floor.vertex_count, 4u);
  EXPECT_FLOAT_EQ(in->floor.vertices[2].x(), 40.0f);
  EXPECT_FLOAT_EQ(in->floor.vertices[2].y(), 30.0f);
  ASSERT_EQ(in->rf.walls().size(), 1u);
  EXPECT_EQ(in->rf.walls()[0].attenuation_db, 7.0);
  ASSERT_EQ(in->rf.obstacles().size(), 1u);
  const RfObstacle& o = in->rf.obstacles()[0];
  ASSERT_EQ(o.footprint.size(), 4u);
  EXPECT_EQ(o.footprint[2], Eigen::Vector2d(35, 8));
  EXPECT_EQ(o.z_max_m, 4.0);
  EXPECT_DOUBLE_EQ(in->rf.model().path_loss_1m_db, 48.7 + 1.8);  // channel 9, as the simulator
  EXPECT_EQ(in->rf.model().path_loss_exponent, 1.8);
  EXPECT_EQ(in->rf.model().planning_margin_db, 3.0);
  EXPECT_EQ(in->candidates.mounting_height_m, 6.0);
  EXPECT_TRUE(in->candidates.on_obstacle_faces);
  EXPECT_EQ(in->goal.max_hdop, 1.2);
  EXPECT_TRUE(std::isinf(in->goal.max_range_m));  // 0 in [plan] = none
  // A tag above the rack sees an anchor above it; one in the next aisle at 1 m does not.
  EXPECT_TRUE(in->rf.LineOfSight({20, 7, 6}, {20, 7, 4.5}));
  EXPECT_FALSE(in->rf.LineOfSight({20, 5, 1}, {20, 9, 1}));
}

TEST(PlanInputsTest, FloorPolygonWinsOverSizeAndBadFloorIsNamed) {
  sim::Scenario s = Parse("[site]\nsize_m = [40.0, 30.0]\nfloor = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]\n");
  Result<PlanInputs> in = PlanInputsFromScenario(s);
  ASSERT_TRUE(in.ok());
  EXPECT_EQ(in->floor.vertex_count, 3u);
  s.floor = {{0, 0}, {10, 10}, {10, 0}, {0, 10}};  // crossing edges
  in = PlanInputsFromScenario(s);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(std::string(in.status().message()).find("t.toml: site floor"), std::string::npos) << in.status().message();
}

}  // namespace
}  // namespace uwb
