#include "firmware/sim/scenario.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace uwb::sim {
namespace {

const std::string kDir = UWB_SIM_SCENARIO_DIR;

TEST(Scenario, LoadsPaperRoom) {
  const ScenarioOrError r = LoadScenario(kDir + "/paper-room.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const Scenario& s = r.scenario();
  EXPECT_EQ(s.name, "paper-room");
  ASSERT_EQ(s.anchors.size(), 5u);
  EXPECT_EQ(s.anchors[0].id, 0x02u);
  EXPECT_DOUBLE_EQ(s.anchors[4].position.x(), 2.77);
  EXPECT_DOUBLE_EQ(s.anchors[4].position.z(), 0.91);
  ASSERT_EQ(s.tags.size(), 1u);
  EXPECT_EQ(s.tags[0].motion.kind, MotionKind::kWaypoints);
  EXPECT_EQ(s.phy.preamble_length, 128);
  EXPECT_EQ(s.ranging.method, RangingMethod::kOneToMany);
  // Truth: the loop (2,2)->(6,2)->(6,7)->(2,7) at 1 m/s, 18 m around, z = 1.
  Truth truth(s);
  EXPECT_TRUE(truth.TagPositionAt(1, 2'000'000'000)->isApprox(Eigen::Vector3d(4, 2, 1)));
  EXPECT_TRUE(truth.TagPositionAt(1, 6'000'000'000)->isApprox(Eigen::Vector3d(6, 4, 1)));
  EXPECT_TRUE(truth.TagPositionAt(1, 20'000'000'000)->isApprox(Eigen::Vector3d(4, 2, 1)));  // looped
  EXPECT_FALSE(truth.TagPositionAt(99, 0).has_value());
}

TEST(Scenario, LoadsPaperGrid) {
  const ScenarioOrError r = LoadScenario(kDir + "/paper-grid.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const ScenarioTag& tag = r.scenario().tags.at(0);
  ASSERT_EQ(tag.motion.points.size(), 35u);
  Truth truth(r.scenario());
  EXPECT_TRUE(truth.TagPositionAt(1, 5'000'000'000)->isApprox(Eigen::Vector3d(2, 2, 0)));
  EXPECT_TRUE(truth.TagPositionAt(1, 15'000'000'000)->isApprox(Eigen::Vector3d(2, 3, 0)));
  EXPECT_TRUE(truth.TagPositionAt(1, 345'000'000'000)->isApprox(Eigen::Vector3d(6, 8, 0)));
}

TEST(Scenario, LoadsWarehouse) {
  const ScenarioOrError r = LoadScenario(kDir + "/warehouse.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const Scenario& s = r.scenario();
  EXPECT_GE(s.anchors.size(), 8u);
  EXPECT_GE(s.tags.size(), 50u);
  EXPECT_GE(s.obstacles.size(), 4u);
  EXPECT_GE(s.walls.size(), 1u);
  EXPECT_EQ(s.phy.channel, 9);
  // A random walk stays in its box and is reproducible.
  const ScenarioTag& fork = s.tags.at(0);
  ASSERT_EQ(fork.motion.kind, MotionKind::kRandomWalk);
  Truth a(s), b(s);
  for (int64_t t = 0; t < 600'000'000'000; t += 7'000'000'000) {
    const Eigen::Vector3d p = *a.TagPositionAt(fork.id, t);
    EXPECT_TRUE((p.array() >= fork.motion.box_min.array() - 1e-9).all());
    EXPECT_TRUE((p.array() <= fork.motion.box_max.array() + 1e-9).all());
    EXPECT_EQ(p, *b.TagPositionAt(fork.id, t));
  }
}

TEST(Scenario, LoadsWarehouseSparseAndHall) {
  const ScenarioOrError sparse = LoadScenario(kDir + "/warehouse-sparse.toml");
  ASSERT_TRUE(sparse.ok()) << sparse.error().ToString();
  EXPECT_EQ(sparse.scenario().anchors.size(), 10u);  // the stress case keeps the old layout
  EXPECT_EQ(sparse.scenario().tags.size(), 60u);
  EXPECT_TRUE(sparse.scenario().plan.given);
  const ScenarioOrError hall = LoadScenario(kDir + "/hall.toml");
  ASSERT_TRUE(hall.ok()) << hall.error().ToString();
  const Scenario& h = hall.scenario();
  EXPECT_EQ(h.size_m, Eigen::Vector3d(100, 60, 10));
  EXPECT_EQ(h.anchors.size(), 40u);
  ASSERT_EQ(h.tags.size(), 500u);
  size_t still = 0;
  for (const ScenarioTag& t : h.tags) still += t.motion.kind == MotionKind::kStatic ? 1 : 0;
  EXPECT_EQ(still, 150u);  // 30 % still, 70 % moving
  EXPECT_GE(h.obstacles.size(), 8u);
}

ScenarioError Broken(const std::string& text) {
  const ScenarioOrError r = ParseScenario(text, "broken.toml");
  EXPECT_FALSE(r.ok());
  return r.ok() ? ScenarioError{} : r.error();
}

TEST(Scenario, PlanTableParsesAndNamesBadKeys) {
  const ScenarioOrError r = ParseScenario(R"([plan]
mounting_height_m = 6.0
grid_m = 0.5
min_anchors = 5
max_hdop = 1.2
obstacle_faces = true
wall_faces = true
columns = [[10.0, 10.0], [20.0, 10.0]]
candidates = [[1.0, 2.0, 3.0]]
first_anchor_id = 300
)", "p.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const ScenarioPlan& p = r.scenario().plan;
  EXPECT_TRUE(p.given);
  EXPECT_EQ(p.mounting_height_m, 6.0);
  EXPECT_EQ(p.grid_m, 0.5);
  EXPECT_EQ(p.min_anchors, 5);
  EXPECT_EQ(p.max_hdop, 1.2);
  EXPECT_TRUE(p.obstacle_faces);
  EXPECT_TRUE(p.wall_faces);
  EXPECT_TRUE(p.outline);  // default
  ASSERT_EQ(p.columns.size(), 2u);
  EXPECT_EQ(p.columns[1], Eigen::Vector2d(20, 10));
  ASSERT_EQ(p.candidates.size(), 1u);
  EXPECT_EQ(p.candidates[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(p.first_anchor_id, 300u);
  EXPECT_FALSE(ParseScenario("", "e.toml").scenario().plan.given);

  ScenarioError e = Broken("[plan]\nmin_anchors = 2\n");
  EXPECT_EQ(e.key, "plan.min_anchors");
  EXPECT_EQ(e.line, 2);
  e = Broken("[plan]\ncolumns = [[1.0, 2.0, 3.0]]\n");
  EXPECT_EQ(e.key, "plan.columns[0]");
  e = Broken("[plan]\nmounting_hieght_m = 3.0\n");
  EXPECT_EQ(e.key, "plan.mounting_hieght_m");
  EXPECT_EQ(e.message, "unknown key");
}

TEST(Scenario, SiteFloorPolygon) {
  const ScenarioOrError ok = ParseScenario("[site]\nfloor = [[0, 0], [4, 0], [4, 3], [0, 3]]\n", "floor.toml");
  ASSERT_TRUE(ok.ok()) << ok.error().ToString();
  ASSERT_EQ(ok.scenario().floor.size(), 4u);
  EXPECT_EQ(ok.scenario().floor[2], Eigen::Vector2d(4, 3));
  EXPECT_TRUE(ParseScenario("[site]\nname = \"x\"\n", "none.toml").scenario().floor.empty());
  const ScenarioError two = Broken("[site]\nfloor = [[0, 0], [4, 0]]\n");
  EXPECT_EQ(two.key, "site.floor");
  EXPECT_EQ(two.line, 2);
  const ScenarioError three_d = Broken("[site]\nfloor = [[0, 0], [4, 0], [4, 3, 1]]\n");
  EXPECT_EQ(three_d.key, "site.floor[2]");
  const ScenarioOrError corridor = LoadScenario(kDir + "/corridor.toml");
  ASSERT_TRUE(corridor.ok()) << corridor.error().ToString();
  EXPECT_EQ(corridor.scenario().floor.size(), 8u);
}

TEST(Scenario, UnknownKeyNamesFileLineAndKey) {
  const ScenarioError e = Broken("[site]\nname = \"x\"\n\n[[anchors]]\nid = 2\nposition = [0, 0, 3]\npostion = 1\n");
  EXPECT_EQ(e.file, "broken.toml");
  EXPECT_EQ(e.line, 7);
  EXPECT_EQ(e.key, "anchors[0].postion");
  EXPECT_EQ(e.message, "unknown key");
  EXPECT_EQ(e.ToString().rfind("broken.toml:7:", 0), 0u) << e.ToString();
}

TEST(Scenario, WrongTypeAndOutOfRange) {
  ScenarioError e = Broken("[channel]\nrange_noise_m = \"big\"\n");
  EXPECT_EQ(e.line, 2);
  EXPECT_EQ(e.key, "channel.range_noise_m");
  EXPECT_EQ(e.message, "expected a number");
  e = Broken("[sim]\nseed = 1\nclock_ppm_spread = 35\n");
  EXPECT_EQ(e.line, 3);
  EXPECT_EQ(e.key, "sim.clock_ppm_spread");
  EXPECT_NE(e.message.find("out of range"), std::string::npos);
  e = Broken("[[anchors]]\nid = 2\nposition = [0, 0]\n");
  EXPECT_EQ(e.line, 3);
  EXPECT_EQ(e.key, "anchors[0].position");
  e = Broken("[[tags]]\nid = 1\nmotion = \"teleport\"\n");
  EXPECT_EQ(e.line, 3);
  EXPECT_EQ(e.key, "tags[0].motion");
  e = Broken("[phy]\npreamble_length = 100\n");
  EXPECT_EQ(e.key, "phy");
  EXPECT_EQ(e.message, "preamble length not supported");
  e = Broken("[ranging]\nmethod = \"tdoa\"\n");
  EXPECT_EQ(e.key, "ranging.method");
}

// Every name of a choice key reaches the enum value it names (not the one at its list position).
TEST(Scenario, ChoiceNamesMapToTheirEnumValues) {
  const auto parse = [](const std::string& phy, const std::string& motion, const std::string& method) {
    const std::string text = "[[tags]]\nid = 1\nmotion = \"" + motion +
                             "\"\nposition = [1, 1, 1]\npoints = [[1, 1, 1], [2, 2, 1]]\n"
                             "box_min = [0, 0, 0]\nbox_max = [3, 3, 2]\n[phy]\n" + phy +
                             "\n[ranging]\nmethod = \"" + method + "\"\n";
    const ScenarioOrError r = ParseScenario(text, "choices.toml");
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().ToString()) << "\n" << text;
    return r.ok() ? r.scenario() : Scenario{};
  };
  for (const auto& [name, sfd] : {std::pair{"ieee8", hal::SfdType::kIeee8}, {"dw8", hal::SfdType::kDecawave8},
                                  {"dw16", hal::SfdType::kDecawave16}, {"ieee4z8", hal::SfdType::kIeee4z8}}) {
    EXPECT_EQ(parse(std::string("sfd = \"") + name + "\"", "static", "one-to-many").phy.sfd, sfd) << name;
  }
  EXPECT_EQ(parse("data_rate = \"850k\"", "static", "one-to-many").phy.data_rate, hal::DataRate::k850kbps);
  EXPECT_EQ(parse("data_rate = \"6m8\"", "static", "one-to-many").phy.data_rate, hal::DataRate::k6M8bps);
  EXPECT_EQ(parse("phr_rate = \"data\"", "static", "one-to-many").phy.phr_rate, hal::PhrRate::kDataRate);
  EXPECT_EQ(parse("phr_rate = \"standard\"", "static", "one-to-many").phy.phr_rate, hal::PhrRate::kStandard);
  for (const auto& [name, kind] : {std::pair{"static", MotionKind::kStatic}, {"waypoints", MotionKind::kWaypoints},
                                   {"stops", MotionKind::kStops}, {"random_walk", MotionKind::kRandomWalk},
                                   {"stop_and_go", MotionKind::kStopAndGo}}) {
    const Scenario sc = parse("", name, "one-to-many");
    ASSERT_EQ(sc.tags.size(), 1u) << name;
    EXPECT_EQ(sc.tags[0].motion.kind, kind) << name;
  }
  for (const auto& [name, method] : {std::pair{"one-to-many", RangingMethod::kOneToMany},
                                     {"ds-twr", RangingMethod::kDsTwr}, {"ss-twr", RangingMethod::kSsTwr}}) {
    EXPECT_EQ(parse("", "static", name).ranging.method, method) << name;
  }
  const ScenarioError e = Broken("[phy]\nsfd = \"dw32\"\n");
  EXPECT_EQ(e.key, "phy.sfd");
  EXPECT_EQ(e.message, "\"dw32\" is not one of \"ieee8\", \"dw8\", \"dw16\", \"ieee4z8\"");
}

TEST(Scenario, MissingRequiredDuplicateIdAndSyntax) {
  ScenarioError e = Broken("[[anchors]]\nid = 2\n");
  EXPECT_EQ(e.key, "anchors[0].position");
  EXPECT_EQ(e.message, "required key missing");
  e = Broken("[[anchors]]\nid = 2\nposition = [0, 0, 1]\n[[tags]]\nid = 2\nmotion = \"static\"\nposition = [1, 1]\n");
  EXPECT_EQ(e.line, 5);
  EXPECT_EQ(e.key, "tags[0].id");
  e = Broken("[site]\nname = = 3\n");
  EXPECT_EQ(e.line, 2);
  EXPECT_TRUE(e.key.empty());
  const ScenarioOrError missing = LoadScenario(kDir + "/no-such-file.toml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().message, "cannot open file");
}

TEST(Scenario, LoadsBehindWallsCorridorAndBiasedFast) {
  const ScenarioOrError bw = LoadScenario(kDir + "/behind-walls.toml");
  ASSERT_TRUE(bw.ok()) << bw.error().ToString();
  EXPECT_EQ(bw.scenario().anchors.size(), 3u);
  EXPECT_FALSE(bw.scenario().sim.diagnostics);
  ASSERT_EQ(bw.scenario().tags.size(), 1u);
  const MotionSpec& m = bw.scenario().tags[0].motion;
  EXPECT_EQ(m.kind, MotionKind::kStopAndGo);
  EXPECT_EQ(m.dwells_s.size(), m.points.size());
  for (const Eigen::Vector3d& p : m.points) EXPECT_DOUBLE_EQ(p.z(), 0.2);
  for (const Wall& w : bw.scenario().walls) {
    EXPECT_GT(w.rf.bias_corr_m, 0);
    EXPECT_GT(w.rf.bias_max_m, 1.0);
  }

  const ScenarioOrError co = LoadScenario(kDir + "/corridor.toml");
  ASSERT_TRUE(co.ok()) << co.error().ToString();
  EXPECT_EQ(co.scenario().anchors.size(), 3u);
  EXPECT_FALSE(co.scenario().sim.diagnostics);

  const ScenarioOrError bf = LoadScenario(kDir + "/biased-fast.toml");
  ASSERT_TRUE(bf.ok()) << bf.error().ToString();
  EXPECT_EQ(bf.scenario().anchors.size(), 8u);
  EXPECT_TRUE(bf.scenario().walls.empty() && bf.scenario().obstacles.empty());
  EXPECT_DOUBLE_EQ(bf.scenario().ranging.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(bf.scenario().channel.outlier_rate, 0.005);
  for (const ScenarioAnchor& a : bf.scenario().anchors) {
    EXPECT_GE(a.range_bias_m, 0.1);
    EXPECT_LE(a.range_bias_m, 0.3);
  }
}

TEST(Scenario, RobustnessKeysParse) {
  const ScenarioOrError r = ParseScenario(
      "[[walls]]\nfrom = [0, 0]\nto = [1, 0]\nbias_corr_m = 0.8\n"
      "[[obstacles]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nbias_corr_m = 2\n"
      "[[anchors]]\nid = 2\nposition = [0, 0, 2]\nrange_bias_m = 0.25\n"
      "[[tags]]\nid = 1\nmotion = \"stop_and_go\"\npoints = [[0, 0], [3, 0], [3, 4]]\n"
      "dwell_s = [5, 0, 12.5]\ndwell_jitter_s = 4\nrange_bias_m = -0.05\n"
      "[[tags]]\nid = 3\nmotion = \"stop_and_go\"\npoints = [[0, 0], [1, 0]]\ndwell_s = 7\n"
      "[channel]\noutlier_rate = 0.01\noutlier_min_m = 0.6\noutlier_max_m = 2.5\n"
      "[sim]\ndiagnostics = false\n",
      "keys.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const Scenario& s = r.scenario();
  EXPECT_DOUBLE_EQ(s.walls[0].rf.bias_corr_m, 0.8);
  EXPECT_DOUBLE_EQ(s.obstacles[0].rf.bias_corr_m, 2.0);
  EXPECT_DOUBLE_EQ(s.anchors[0].range_bias_m, 0.25);
  EXPECT_DOUBLE_EQ(s.tags[0].range_bias_m, -0.05);
  EXPECT_EQ(s.tags[0].motion.kind, MotionKind::kStopAndGo);
  EXPECT_EQ(s.tags[0].motion.dwells_s, (std::vector<double>{5, 0, 12.5}));
  EXPECT_DOUBLE_EQ(s.tags[0].motion.dwell_jitter_s, 4.0);
  EXPECT_TRUE(s.tags[1].motion.dwells_s.empty());
  EXPECT_DOUBLE_EQ(s.tags[1].motion.dwell_s, 7.0);
  EXPECT_DOUBLE_EQ(s.channel.outlier_rate, 0.01);
  EXPECT_DOUBLE_EQ(s.channel.outlier_min_m, 0.6);
  EXPECT_DOUBLE_EQ(s.channel.outlier_max_m, 2.5);
  EXPECT_FALSE(s.sim.diagnostics);
  // Defaults keep today's behaviour: one bias per link, no outliers, diagnostics on, no LOS bias.
  const ScenarioOrError d = ParseScenario("[[walls]]\nfrom = [0, 0]\nto = [1, 0]\n[[anchors]]\nid = 2\nposition = [0, 0, 2]\n", "d.toml");
  ASSERT_TRUE(d.ok()) << d.error().ToString();
  EXPECT_EQ(d.scenario().walls[0].rf.bias_corr_m, 0.0);
  EXPECT_EQ(d.scenario().anchors[0].range_bias_m, 0.0);
  EXPECT_EQ(d.scenario().channel.outlier_rate, 0.0);
  EXPECT_TRUE(d.scenario().sim.diagnostics);
}

TEST(Scenario, RobustnessKeysRejectBadValuesNamingFileLineAndKey) {
  struct Case {
    std::string text;
    int line;
    std::string key, message_part;
  };
  const std::string tag = "[[tags]]\nid = 1\nmotion = \"stop_and_go\"\npoints = [[0, 0], [1, 0]]\n";
  const Case cases[] = {
      {"[[walls]]\nfrom = [0, 0]\nto = [1, 0]\nbias_corr_m = -1\n", 4, "walls[0].bias_corr_m", "out of range"},
      {"[[obstacles]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nbias_corr_m = \"far\"\n", 4, "obstacles[0].bias_corr_m",
       "expected a number"},
      {"[[anchors]]\nid = 2\nposition = [0, 0, 2]\nrange_bias_m = 11\n", 4, "anchors[0].range_bias_m", "out of range"},
      {"[channel]\noutlier_rate = 1.5\n", 2, "channel.outlier_rate", "out of range"},
      {"[channel]\noutlier_min_m = -0.5\n", 2, "channel.outlier_min_m", "out of range"},
      {"[channel]\noutlier_min_m = 2.0\noutlier_max_m = 1.0\n", 3, "channel.outlier_max_m", "outlier_max_m must be >= outlier_min_m"},
      {"[channel]\noutlier_min_m = 5.0\n", 2, "channel.outlier_min_m", "outlier_max_m must be >= outlier_min_m"},
      {"[sim]\ndiagnostics = 0\n", 2, "sim.diagnostics", "expected true or false"},
      {tag + "dwell_s = [1, 2, 3]\n", 5, "tags[0].dwell_s", "expected one rest per point (2), got 3"},
      {tag + "dwell_s = [1, -2]\n", 5, "tags[0].dwell_s[1]", "out of range"},
      {tag + "dwell_jitter_s = -1\n", 5, "tags[0].dwell_jitter_s", "out of range"},
      {"[[tags]]\nid = 1\nmotion = \"stop_and_go\"\npoints = [[0, 0]]\n", 4, "tags[0].points", "a path needs >= 2 points"},
      {"[[tags]]\nid = 1\nmotion = \"waypoints\"\npoints = [[0, 0], [1, 0]]\ndwell_s = [1, 2]\n", 5, "tags[0].dwell_s",
       "needs motion = \"stop_and_go\""},
  };
  for (const Case& c : cases) {
    const ScenarioError e = Broken(c.text);
    EXPECT_EQ(e.line, c.line) << c.text << e.ToString();
    EXPECT_EQ(e.key, c.key) << c.text;
    EXPECT_NE(e.message.find(c.message_part), std::string::npos) << e.message;
    EXPECT_EQ(e.ToString().rfind("broken.toml:" + std::to_string(c.line) + ":", 0), 0u) << e.ToString();
  }
}

TEST(Scenario, OverridesReplaceSeedAndTurnDiagnosticsOff) {
  ScenarioOrError r = LoadScenario(kDir + "/paper-room.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  Scenario s = r.scenario();
  ApplyOverrides({}, s);
  EXPECT_EQ(s.sim.seed, 2024u);
  EXPECT_TRUE(s.sim.diagnostics);
  ScenarioOverrides o;
  o.seed = 77;
  o.no_diagnostics = true;
  ApplyOverrides(o, s);
  EXPECT_EQ(s.sim.seed, 77u);
  EXPECT_FALSE(s.sim.diagnostics);
}

// The random rests of stop_and_go follow [sim] seed (so --seed varies them), reproducibly.
TEST(Scenario, StopAndGoRestsFollowTheSimSeed) {
  const std::string text =
      "[[tags]]\nid = 1\nmotion = \"stop_and_go\"\npoints = [[0, 0], [5, 0]]\ndwell_s = 10\ndwell_jitter_s = 10\n"
      "speed_mps = 1\n[sim]\nseed = ";
  auto first_departure_s = [&](int seed) {
    ScenarioOrError r = ParseScenario(text + std::to_string(seed) + "\n", "seed.toml");
    EXPECT_TRUE(r.ok());
    Truth truth(r.scenario());
    for (int64_t t = 0;; t += 10'000'000) {  // 10 ms steps
      if (truth.TagPositionAt(1, t)->x() > 0) return double(t) * 1e-9;
    }
  };
  const double a = first_departure_s(1);
  EXPECT_GE(a, 10.0);
  EXPECT_LE(a, 20.01);
  EXPECT_DOUBLE_EQ(first_departure_s(1), a);
  EXPECT_NE(first_departure_s(2), a);
}

}  // namespace
}  // namespace uwb::sim
