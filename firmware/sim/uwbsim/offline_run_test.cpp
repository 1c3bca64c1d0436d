// uwbsim offline runs of the robustness scenarios: no-diagnostics output, and every new scenario
// running with its own and other seeds.
#include "firmware/sim/uwbsim/offline_run.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sdk/uwbctl/replay/replay.h"

namespace uwb::sim {
namespace {

const std::string kDir = UWB_SIM_SCENARIO_DIR;
namespace fs = std::filesystem;

std::vector<std::vector<std::string>> Rows(const fs::path& p) {  // unquoted CSV, header first
  std::ifstream in(p);
  std::vector<std::vector<std::string>> out;
  for (std::string l; std::getline(in, l);) {
    std::vector<std::string> f;
    std::stringstream ss(l);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (!l.empty() && l.back() == ',') f.emplace_back();
    out.push_back(f);
  }
  return out;
}

Scenario Load(const std::string& path) {
  ScenarioOrError r = LoadScenario(path);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().ToString());
  return r.ok() ? r.scenario() : Scenario{};
}

fs::path RunInto(const Scenario& sc, const std::string& name, double seconds, OfflineSummary* s) {
  const fs::path dir = fs::temp_directory_path() / ("uwbsim_offline_run_test_" + name);
  fs::remove_all(dir);
  OfflineOptions o;
  o.duration_s = seconds;
  o.out_dir = dir.string();
  std::string error;
  EXPECT_TRUE(RunOffline(sc, o, s, &error)) << error;
  return dir;
}

// A static tag with three anchors in view and a fourth behind a light wall that makes its first
// path weak (rx - fp about 13 dB): with diagnostics the tag flags that range as NLOS.
const char* kNlosSite = R"(
[[walls]]
from = [5.0, 3.0]
to = [5.0, 9.0]
attenuation_db = 2.0
fp_extra_db = 10.0
[[anchors]]
id = 2
position = [0.0, 0.0, 2.5]
[[anchors]]
id = 3
position = [8.0, 0.0, 2.5]
[[anchors]]
id = 4
position = [0.0, 8.0, 2.5]
[[anchors]]
id = 5
position = [8.0, 8.0, 2.5]
[[tags]]
id = 1
motion = "static"
position = [3.0, 5.0]
height_m = 1.0
)";

TEST(OfflineRun, WithoutDiagnosticsPowerColumnsAreEmptyAndTheNlosTestNeverFires) {
  ScenarioOrError parsed = ParseScenario(kNlosSite, "nlos.toml");
  ASSERT_TRUE(parsed.ok()) << parsed.error().ToString();
  const Scenario with = parsed.scenario();
  Scenario without = with;
  ScenarioOverrides o;
  o.no_diagnostics = true;  // what uwbsim --no-diagnostics does
  ApplyOverrides(o, without);

  OfflineSummary s;
  const fs::path on = RunInto(with, "diag_on", 3, &s);
  const fs::path off = RunInto(without, "diag_off", 3, &s);
  ASSERT_GT(s.ranges, 50u);
  ASSERT_GT(s.nlos_ranges, 10u);

  const auto on_ranges = Rows(on / "ranges.csv");
  const auto off_ranges = Rows(off / "ranges.csv");
  ASSERT_EQ(off_ranges[0], (std::vector<std::string>{"t_ns", "tag", "anchor", "range_m", "rx_dbm", "fp_dbm"}));
  ASSERT_GT(off_ranges.size(), 50u);
  for (size_t i = 1; i < off_ranges.size(); ++i) {
    ASSERT_EQ(off_ranges[i].size(), 6u) << i;
    EXPECT_FALSE(off_ranges[i][3].empty());
    EXPECT_EQ(off_ranges[i][4], "") << i;
    EXPECT_EQ(off_ranges[i][5], "") << i;
  }
  for (size_t i = 1; i < on_ranges.size(); ++i) EXPECT_FALSE(on_ranges[i][4].empty()) << i;

  // The tag's own NLOS count (positions.csv column "nlos"): > 0 with diagnostics, 0 without.
  auto nlos_total = [](const fs::path& dir) {
    const auto rows = Rows(dir / "positions.csv");
    size_t col = 0;
    while (col < rows[0].size() && rows[0][col] != "nlos") ++col;
    EXPECT_LT(col, rows[0].size());
    long n = 0;
    for (size_t i = 1; i < rows.size(); ++i) n += std::stol(rows[i].at(col));
    EXPECT_GT(rows.size(), 10u);
    return n;
  };
  EXPECT_GT(nlos_total(on), 0);
  EXPECT_EQ(nlos_total(off), 0);

  // uwbctl replay reads the empty power fields as "unknown": no bad rows, every row used.
  ReplayOptions ro;
  ro.anchors_path = (off / "anchors.csv").string();
  ro.ranges_path = (off / "ranges.csv").string();
  ro.out_path = (off / "replayed.csv").string();
  const ReplayResult rr = RunReplay(ro);
  ASSERT_EQ(rr.outcome, ReplayOutcome::kOk) << rr.error;
  EXPECT_EQ(rr.stats.bad_rows_total, 0u);
  EXPECT_EQ(rr.stats.rows_used, off_ranges.size() - 1);
}

// Every robustness scenario loads, runs a few simulated seconds with its own seed and another,
// and yields ranges (with power columns as its diagnostics setting says).
TEST(OfflineRun, RobustnessScenariosRunWithAnySeed) {
  for (const char* name : {"behind-walls", "corridor", "biased-fast"}) {
    for (uint64_t seed : {0ull, 4242ull}) {
      Scenario sc = Load(kDir + "/" + name + ".toml");
      if (seed != 0) {
        ScenarioOverrides o;
        o.seed = seed;
        ApplyOverrides(o, sc);
      }
      OfflineSummary s;
      const fs::path dir = RunInto(sc, std::string(name) + "_" + std::to_string(seed), 3, &s);
      EXPECT_GT(s.ranges, 10u) << name << " seed " << seed;
      const auto rows = Rows(dir / "ranges.csv");
      ASSERT_GT(rows.size(), 10u) << name;
      std::set<std::string> anchors;
      for (size_t i = 1; i < rows.size(); ++i) {
        anchors.insert(rows[i][2]);
        EXPECT_EQ(rows[i][4].empty(), !sc.sim.diagnostics) << name << " row " << i;
      }
      EXPECT_GE(anchors.size(), 1u);
    }
  }
}

// biased-fast ranges at 100 Hz with all 8 anchors in every round (the TDMA slot fits them).
TEST(OfflineRun, BiasedFastRangesEightAnchorsAt100Hz) {
  OfflineSummary s;
  RunInto(Load(kDir + "/biased-fast.toml"), "biased_fast_rate", 2, &s);
  EXPECT_NEAR(double(s.ranges) / 2.0, 800.0, 20.0);
  EXPECT_LT(s.round_time_ms_p99, 10.0);
}

}  // namespace
}  // namespace uwb::sim
