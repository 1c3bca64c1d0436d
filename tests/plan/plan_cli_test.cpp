// End-to-end tests of `uwbctl plan`: the real binary, run as a process on temporary files.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "daemon/store/survey_csv.h"
#include "firmware/sim/scenario.h"
#include "tests/replay/uwbctl_runner.h"

namespace uwb {
namespace {

// 20 x 10 m split by a 4 m wall at x = 10 (higher than the 3 m candidates): each half needs its own
// four anchors.
const char* kSplitRoom = R"([site]
name = "split"
size_m = [20.0, 10.0, 4.0]

[[walls]]
from = [10.0, 0.0]
to = [10.0, 10.0]
height_m = 4.0

[plan]
mounting_height_m = 3.0
outline_spacing_m = 2.5
columns = [[9.7, 0.3], [9.7, 9.7], [10.3, 0.3], [10.3, 9.7]]
)";

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

TEST(PlanCli, PlansASplitRoomWritesSurveyAndSvgAndReEvaluatesIt) {
  TempDir dir("plan_cli");
  const std::string scenario = dir.Write("split.toml", kSplitRoom);
  const ProcessResult r = RunUwbctl({"plan", scenario, "--out-csv", dir.File("survey.csv"), "--out-svg",
                                     dir.File("coverage.svg"), "--out-toml", dir.File("anchors.toml")},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("coverage: 100.0 % (200 of 200 points, grid 1.00 m)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("goal: >= 4 LOS anchors, HDOP <= 1.50"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("time: "), std::string::npos);
  EXPECT_NE(r.err.find("coverage matrix"), std::string::npos) << r.err;  // progress

  const Result<std::vector<SurveyRow>> rows = LoadSurveyCsvFile(dir.File("survey.csv"));
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  int west = 0, east = 0;
  for (const SurveyRow& row : *rows) (row.x_m < 10 ? west : east)++;
  EXPECT_GE(west, 4);
  EXPECT_GE(east, 4);
  EXPECT_NE(r.out.find("anchors: " + std::to_string(rows->size()) + " (of "), std::string::npos) << r.out;
  const std::string svg = ReadFile(dir.File("coverage.svg"));
  EXPECT_EQ(svg.rfind("<svg ", 0), 0u);
  EXPECT_EQ(Count(svg, "class=\"anchor\""), rows->size());
  EXPECT_EQ(Count(svg, "<rect x="), 200u + 4u);  // 200 cells + 4 legend keys
  EXPECT_EQ(Count(ReadFile(dir.File("anchors.toml")), "[[anchors]]"), rows->size());

  // The survey evaluated: the same coverage. Only its west anchors: the east half (100 points) fails.
  const ProcessResult again = RunUwbctl(
      {"plan", scenario, "--survey", dir.File("survey.csv"), "-q", "--out-points", dir.File("points.csv")}, dir.path());
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const std::string points = ReadFile(dir.File("points.csv"));
  EXPECT_EQ(points.rfind("x,y,z,los_anchors,hdop,meets_goal\n0.500,0.500,1.000,", 0), 0u) << points.substr(0, 80);
  EXPECT_EQ(Count(points, ",1\n"), 200u);  // every point meets the goal
  EXPECT_NE(again.out.find("coverage: 100.0 %"), std::string::npos) << again.out;
  EXPECT_TRUE(again.err.empty()) << again.err;
  std::string west_only = "id,x,y,z\n";
  for (const SurveyRow& row : *rows)
    if (row.x_m < 10) west_only += row.id + "," + std::to_string(row.x_m) + "," + std::to_string(row.y_m) + "," +
                                   std::to_string(row.z_m) + "\n";
  const ProcessResult half =
      RunUwbctl({"plan", scenario, "--survey", dir.Write("west.csv", west_only), "-q"}, dir.path());
  ASSERT_EQ(half.exit_code, 0) << half.err;
  EXPECT_NE(half.out.find("coverage: 50.0 % (100 of 200 points"), std::string::npos) << half.out;
  EXPECT_NE(half.out.find("fewest LOS anchors: 0"), std::string::npos) << half.out;
}

TEST(PlanCli, CommandLineOverridesTheGoal) {
  TempDir dir("plan_cli_goal");
  const std::string scenario = dir.Write("split.toml", kSplitRoom);
  const ProcessResult r = RunUwbctl({"plan", scenario, "--goal-anchors", "5", "--hdop", "2.5", "--grid", "2", "-q"},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("goal: >= 5 LOS anchors, HDOP <= 2.50"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("of 50 points, grid 2.00 m"), std::string::npos) << r.out;
  EXPECT_EQ(RunUwbctl({"plan", scenario, "--goal-anchors", "2"}, dir.path()).exit_code, 1);  // usage
}

TEST(PlanCli, BadInputFilesAreNamed) {
  TempDir dir("plan_cli_bad");
  // An unknown [plan] key: file, line and key.
  const std::string bad = dir.Write("bad.toml", "[site]\nsize_m = [10.0, 10.0]\n[plan]\nmounting_heigth_m = 3.0\n");
  ProcessResult r = RunUwbctl({"plan", bad}, dir.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad + ":4:21: plan.mounting_heigth_m: unknown key"), std::string::npos) << r.err;
  // A missing file.
  r = RunUwbctl({"plan", dir.File("nope.toml")}, dir.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nope.toml:0:0: cannot open file"), std::string::npos) << r.err;
  // A bad survey: file and line.
  const std::string ok = dir.Write("ok.toml", kSplitRoom);
  const std::string survey = dir.Write("s.csv", "id,x,y,z\na,1,2,3\nb,abc,2,3\n");
  r = RunUwbctl({"plan", ok, "--survey", survey}, dir.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("s.csv:3: x"), std::string::npos) << r.err;
  // An output that cannot be written.
  r = RunUwbctl({"plan", ok, "-q", "--out-svg", dir.File("no/such/dir/c.svg")}, dir.path());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("c.svg: cannot write"), std::string::npos) << r.err;
}

// warehouse.toml and hall.toml carry the planner's layout (see their [[anchors]] comments): planning
// them again gives the same anchors (to the file's 1 mm), and the planned layout covers the floor.
void ExpectShippedLayoutIsThePlan(const std::string& name, size_t points) {
  TempDir dir("plan_cli_" + name);
  const std::string path = std::string(UWB_SIM_SCENARIO_DIR) + "/" + name + ".toml";
  const ProcessResult r = RunUwbctl({"plan", path, "-q", "--out-csv", dir.File("planned.csv")}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("coverage: 100.0 % (" + std::to_string(points) + " of " + std::to_string(points)), std::string::npos)
      << r.out;
  const Result<std::vector<SurveyRow>> planned = LoadSurveyCsvFile(dir.File("planned.csv"));
  ASSERT_TRUE(planned.ok()) << planned.status().ToString();
  const sim::ScenarioOrError shipped = sim::LoadScenario(path);
  ASSERT_TRUE(shipped.ok()) << shipped.error().ToString();
  const auto& anchors = shipped.scenario().anchors;
  ASSERT_EQ(anchors.size(), planned->size()) << name << ": re-run the command in its [[anchors]] comment";
  for (size_t i = 0; i < anchors.size(); ++i) {
    EXPECT_EQ(anchors[i].id, 256 + i);
    EXPECT_LT((anchors[i].position - Eigen::Vector3d((*planned)[i].x_m, (*planned)[i].y_m, (*planned)[i].z_m)).norm(),
              2e-3)
        << name << " anchor " << i;
  }
}

TEST(PlanCli, ShippedWarehouseAnchorsAreThePlan) { ExpectShippedLayoutIsThePlan("warehouse", 960); }
TEST(PlanCli, ShippedHallAnchorsAreThePlan) { ExpectShippedLayoutIsThePlan("hall", 5280); }

TEST(PlanCli, SparseWarehouseCoversLittle) {
  // The 10 hand-placed anchors of the stress case, evaluated with the same goal.
  TempDir dir("plan_cli_sparse");
  const std::string path = std::string(UWB_SIM_SCENARIO_DIR) + "/warehouse-sparse.toml";
  const sim::ScenarioOrError s = sim::LoadScenario(path);
  ASSERT_TRUE(s.ok()) << s.error().ToString();
  std::string csv = "id,x,y,z\n";
  for (const auto& a : s.scenario().anchors)
    csv += std::to_string(a.id) + "," + std::to_string(a.position.x()) + "," + std::to_string(a.position.y()) + "," +
           std::to_string(a.position.z()) + "\n";
  const ProcessResult r = RunUwbctl({"plan", path, "-q", "--survey", dir.Write("sparse.csv", csv)}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("anchors: 10\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("coverage: 1.7 % (17 of 960 points"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace uwb
