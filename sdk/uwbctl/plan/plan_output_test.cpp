// Survey CSV and SVG coverage map of `uwbctl plan`.
#include "sdk/uwbctl/plan/plan_output.h"

#include <gtest/gtest.h>

#include "daemon/store/survey_csv.h"

namespace uwb {
namespace {

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

TEST(PlanOutputTest, SurveyCsvReadsBackWithTheSurveyLoader) {
  const std::vector<Eigen::Vector3d> a = {{0.3, 0.3, 6}, {20.125, 29.7, 6}};
  const std::vector<std::string> ids = {AnchorId(256), AnchorId(257)};
  const std::string csv = RenderSurveyCsv(a, ids);
  EXPECT_EQ(csv, "id,x,y,z\n0x100,0.3000,0.3000,6.0000\n0x101,20.1250,29.7000,6.0000\n");
  const Result<std::vector<SurveyRow>> rows = ParseSurveyCsv("plan.csv", csv);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[1].id, "0x101");
  EXPECT_DOUBLE_EQ((*rows)[1].x_m, 20.125);
}

TEST(PlanOutputTest, SvgHasOneCellPerPointAndEveryFeature) {
  const SiteBounds floor = SiteBounds::Box(0, 0, 10, 5);
  const SiteRf rf(RfModel{}, {RfWall{{5, 0}, {5, 2}, 3, 6}}, {RfObstacle{{{1, 1}, {2, 1}, {2, 2}, {1, 2}}, 0, 2, 10}});
  const std::vector<Eigen::Vector3d> anchors = {{0.5, 0.5, 3}, {9.5, 4.5, 3}};
  const std::vector<std::string> ids = {"0x100", "0x101"};
  CoverageReport rep;
  PointCoverage good, short1, short2, dop;
  good.meets_goal = true;
  good.los_anchors = 4;
  short1.los_anchors = 3;
  short2.los_anchors = 1;
  dop.los_anchors = 5;
  dop.hdop = 3;
  rep.points = {good, short1, short2, dop};
  rep.meeting_goal = 1;
  rep.share = 0.25;
  CoverageMap m{&floor, &rf, &anchors, &ids, &rep, CoverageGoal{}, 1.0, "t <&>"};
  const std::string svg = RenderCoverageSvg(m);
  EXPECT_EQ(svg.rfind("<svg ", 0), 0u);
  EXPECT_EQ(Count(svg, "#4caf50\"><title>"), 1u);  // green cell
  EXPECT_EQ(Count(svg, "#ff9800\"><title>"), 1u);  // one short
  EXPECT_EQ(Count(svg, "#e53935\"><title>"), 1u);  // two+ short
  EXPECT_EQ(Count(svg, "#ffeb3b\"><title>"), 1u);  // HDOP
  EXPECT_EQ(Count(svg, "class=\"anchor\""), 2u);
  EXPECT_EQ(Count(svg, "class=\"wall\""), 1u);
  EXPECT_EQ(Count(svg, "class=\"obstacle\""), 1u);
  EXPECT_NE(svg.find("t &lt;&amp;&gt;"), std::string::npos);
  EXPECT_NE(svg.find("1 of 4 points (25.0 %)"), std::string::npos);
  EXPECT_NE(svg.find(">0x101</text>"), std::string::npos);
}

TEST(PlanOutputTest, CoveragePercentRoundsDown) {
  CoverageReport c;
  c.points.resize(3840);
  c.meeting_goal = 3839;
  EXPECT_DOUBLE_EQ(CoveragePercent(c), 99.9);  // 99.97: not shown as 100.0
  c.meeting_goal = 3840;
  EXPECT_DOUBLE_EQ(CoveragePercent(c), 100.0);
  c.meeting_goal = 17;
  c.points.resize(960);
  EXPECT_DOUBLE_EQ(CoveragePercent(c), 1.7);
}

}  // namespace
}  // namespace uwb
