// End to end in the simulator: the firmware boards of firmware/app on the simulated DW3000 medium.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/time/device_time.h"
#include "firmware/sim/uwbsim/offline_run.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "sdk/uwbctl/replay/replay.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

using testing::RecordingObserver;
using testing::ScenarioFromFile;
using testing::ScenarioFromText;

const std::string kScenarioDir = UWB_SCENARIO_DIR;

// Runs `scenario` with preconfigured boards for `seconds`; returns the recorded measurements.
RecordingObserver RunSite(const sim::Scenario& scenario, double seconds, bool calibrated) {
  sim::SiteOptions o;
  o.calibrated_antenna_delays = calibrated;
  sim::SimSite site(scenario, o);
  RecordingObserver rec;
  site.SetObserver(&rec);
  EXPECT_TRUE(site.Boot().ok());
  site.world().RunUntil(int64_t(seconds * double(sim::kPsPerS)));
  site.SetObserver(nullptr);
  return rec;
}

TEST(SimEndToEnd, PaperRoomStaticLosTagEkfWithin10cm) {
  sim::Scenario sc = ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  ASSERT_EQ(sc.tags.size(), 1u);
  sc.tags[0].motion.kind = sim::MotionKind::kStatic;
  sc.tags[0].motion.points = {Eigen::Vector3d(4.0, 4.5, 1.0)};
  const Eigen::Vector3d truth(4.0, 4.5, 1.0);
  const RecordingObserver rec = RunSite(sc, 30, /*calibrated=*/true);
  size_t checked = 0;
  double worst = 0, sum = 0;
  for (const auto& t : rec.tracks) {
    if (t.state.t_ns < 2'000'000'000) continue;  // converged after 2 s
    const double err = (t.state.position.cast<double>() - truth).norm();
    worst = std::max(worst, err);
    sum += err;
    ++checked;
  }
  ASSERT_GT(checked, 250u);  // 10 Hz for 28 s
  EXPECT_LT(worst, 0.10) << "mean " << sum / double(checked);
  EXPECT_LT(sum / double(checked), 0.05);
  EXPECT_EQ(rec.missing, 0u);
}

TEST(SimEndToEnd, PaperRoomWalkingTagIsTracked) {
  const sim::Scenario sc = ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  sim::OfflineOptions o;
  o.duration_s = 20;
  o.site.calibrated_antenna_delays = true;
  sim::OfflineSummary s;
  std::string error;
  ASSERT_TRUE(sim::RunOffline(sc, o, &s, &error)) << error;
  EXPECT_NEAR(s.updates_per_s_total, 10.0, 0.5);
  EXPECT_LT(s.round_time_ms_median, 5.0);
  EXPECT_LT(std::fabs(s.range_error_m_mean), 0.02);
  EXPECT_LT(s.range_error_m_std, 0.06);
  EXPECT_EQ(s.collisions, 0u);
}

std::string PairScenario(const char* method, double anchor_ppm, double tag_ppm, double rate_hz) {
  std::ostringstream t;
  t << "[site]\nname = \"pair\"\nsize_m = [12.0, 4.0, 3.0]\n"
    << "[[anchors]]\nid = 2\nposition = [0.5, 2.0, 2.0]\nclock_ppm = " << anchor_ppm << "\n"
    << "[[tags]]\nid = 1\nmotion = \"static\"\nposition = [8.5, 2.0, 1.0]\nclock_ppm = " << tag_ppm
    << "\n[channel]\npower_bias = false\n"
    << "[sim]\nseed = 7\nclock_drift_ppm_per_sqrt_s = 0.0\n"
    << "[ranging]\nmethod = \"" << method << "\"\nrate_hz = " << rate_hz << "\n";
  return t.str();
}

double TrueDistance() { return (Eigen::Vector3d(8.5, 2.0, 1.0) - Eigen::Vector3d(0.5, 2.0, 2.0)).norm(); }

TEST(SimEndToEnd, AsymmetricDsTwrBiasBelow1cmAcrossClockOffsets) {
  const double pairs[][2] = {{20, -20}, {-20, 20}, {0, 20}, {-20, 0}, {15, 15}, {-18, -18}};
  for (const auto& p : pairs) {
    const sim::Scenario sc = ScenarioFromText(PairScenario("one-to-many", p[0], p[1], 100));
    const RecordingObserver rec = RunSite(sc, 10, /*calibrated=*/true);
    ASSERT_GT(rec.ranges.size(), 900u);
    // The raw TWR range: the scenario turns the channel's power-dependent bias off, so the
    // firmware's power-bias correction is not part of what is measured here.
    double sum = 0;
    for (const auto& r : rec.ranges) sum += r.raw_range_m - TrueDistance();
    const double bias = sum / double(rec.ranges.size());
    EXPECT_LT(std::fabs(bias), 0.01) << "anchor " << p[0] << " ppm, tag " << p[1] << " ppm";
  }
}

TEST(SimEndToEnd, SsTwrDriftErrorShowsUnlessCorrected) {
  const double pairs[][2] = {{20, -20}, {-20, 20}, {10, 0}};
  for (const auto& p : pairs) {
    const sim::Scenario sc = ScenarioFromText(PairScenario("ss-twr", p[0], p[1], 100));
    const RecordingObserver rec = RunSite(sc, 5, /*calibrated=*/true);
    ASSERT_GT(rec.ranges.size(), 400u);
    double corrected = 0, uncorrected = 0, predicted = 0;
    for (const auto& r : rec.ranges) {
      const double c = r.clock_offset_ppm * 1e-6;
      // ToF corrected = (Ra - Db (1 - c)) / 2, so the uncorrected (Ra - Db) / 2 is it minus Db c / 2.
      const double raw_tof = r.tof_ticks - r.reply_ticks * c / 2;
      corrected += r.raw_range_m - TrueDistance();
      uncorrected += DeviceTicksToMetres(raw_tof) - TrueDistance();
      // Theory: error = Db (eA - eB) / 2 (tag A, anchor B), Db in true time.
      predicted += DeviceTicksToMetres(r.reply_ticks * (p[1] - p[0]) * 1e-6 / 2);
    }
    const double n = double(rec.ranges.size());
    EXPECT_LT(std::fabs(corrected / n), 0.02) << p[0] << "/" << p[1];
    if (p[0] != p[1]) {
      EXPECT_GT(std::fabs(uncorrected / n), 0.5) << p[0] << "/" << p[1];
      EXPECT_NEAR(uncorrected / n, predicted / n, 0.05 + 0.05 * std::fabs(predicted / n));
    }
  }
}

std::vector<std::string> Lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(SimEndToEnd, OfflineOutputFilesAreWellFormedAndReplayable) {
  const auto dir = std::filesystem::temp_directory_path() / "uwbsim_offline_test";
  std::filesystem::remove_all(dir);
  const sim::Scenario sc = ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  sim::OfflineOptions o;
  o.duration_s = 10;
  o.out_dir = dir.string();
  sim::OfflineSummary s;
  std::string error;
  ASSERT_TRUE(sim::RunOffline(sc, o, &s, &error)) << error;

  const auto ranges = Lines(dir / "ranges.csv");
  ASSERT_GT(ranges.size(), 400u);
  EXPECT_EQ(ranges[0], "t_ns,tag,anchor,range_m,rx_dbm,fp_dbm");
  const auto truth = Lines(dir / "truth.csv");
  EXPECT_EQ(truth[0], "t_ns,tag,x,y,z");
  EXPECT_EQ(truth.size(), s.rounds + 1);
  const auto positions = Lines(dir / "positions.csv");
  EXPECT_EQ(positions[0], std::string(kPositionsHeader));
  EXPECT_GT(positions.size(), 90u);
  for (const auto* file : {&ranges, &truth, &positions}) {
    const size_t commas = size_t(std::count((*file)[0].begin(), (*file)[0].end(), ','));
    for (const auto& l : *file) EXPECT_EQ(size_t(std::count(l.begin(), l.end(), ',')), commas) << l;
  }
  std::ifstream js(dir / "summary.json");
  const std::string json((std::istreambuf_iterator<char>(js)), std::istreambuf_iterator<char>());
  for (const char* key : {"\"round_time_ms\"", "\"median\"", "\"p99\"", "\"updates_per_s\"", "\"frames\"",
                          "\"collisions\"", "\"lost_rounds\"", "\"range_error_m\"", "\"mean\"", "\"std\"",
                          "\"wall_time_s\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
  // The ranges are in the format uwbctl replay reads (with the anchors file written beside them).
  ReplayOptions ro;
  ro.anchors_path = (dir / "anchors.csv").string();
  ro.ranges_path = (dir / "ranges.csv").string();
  ro.out_path = (dir / "replayed.csv").string();
  const ReplayResult rr = RunReplay(ro);
  ASSERT_EQ(rr.outcome, ReplayOutcome::kOk) << rr.error;
  EXPECT_EQ(rr.stats.rows, ranges.size() - 1);
  EXPECT_EQ(rr.stats.bad_rows_total, 0u);
  EXPECT_GT(rr.stats.fixes, 90u);
  std::filesystem::remove_all(dir);
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}

// POSITIONS.csv rows keyed by "t_ns,tag", each row's fields by column name.
std::map<std::string, std::map<std::string, std::string>> PositionRows(const std::filesystem::path& p) {
  const auto lines = Lines(p);
  std::map<std::string, std::map<std::string, std::string>> rows;
  if (lines.empty()) return rows;
  const auto header = Split(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) {
    const auto f = Split(lines[i]);
    auto& row = rows[f.at(0) + "," + f.at(1)];
    for (size_t c = 0; c < header.size() && c < f.size(); ++c) row[header[c]] = f[c];
  }
  return rows;
}

// The quality columns mean the same on both paths that write POSITIONS.csv: the tag firmware's own
// EKF (uwbsim --offline positions.csv) and `uwbctl replay` of the ranges the tags measured. The
// paper-grid tag jumps 1 m at t = 10 s, so the epochs after the jump have gate-rejected ranges.
TEST(SimEndToEnd, TagAndReplayAgreeOnTheQualityColumns) {
  const auto dir = std::filesystem::temp_directory_path() / "uwbsim_quality_test";
  std::filesystem::remove_all(dir);
  const sim::Scenario sc = ScenarioFromFile(kScenarioDir + "/paper-grid.toml");
  sim::OfflineOptions o;
  o.duration_s = 11;
  o.out_dir = dir.string();
  sim::OfflineSummary s;
  std::string error;
  ASSERT_TRUE(sim::RunOffline(sc, o, &s, &error)) << error;
  ReplayOptions ro;
  ro.anchors_path = (dir / "anchors.csv").string();
  ro.ranges_path = (dir / "ranges.csv").string();
  ro.out_path = (dir / "replayed.csv").string();
  ro.estimator = ReplayEstimator::kEkf;  // the tags' own estimator
  const ReplayResult rr = RunReplay(ro);
  ASSERT_EQ(rr.outcome, ReplayOutcome::kOk) << rr.error;

  const auto tag = PositionRows(dir / "positions.csv");
  const auto replayed = PositionRows(dir / "replayed.csv");
  size_t compared = 0, with_rejections = 0;
  for (const auto& [key, row] : tag) {
    const auto it = replayed.find(key);
    if (it == replayed.end()) continue;
    const auto& other = it->second;
    ++compared;
    EXPECT_EQ(row.at("anchors_fused"), other.at("anchors_fused")) << key;
    EXPECT_EQ(row.at("anchors_rejected"), other.at("anchors_rejected")) << key;
    EXPECT_EQ(row.at("nlos"), other.at("nlos")) << key;
    // The same ranges, rounded to 0.1 mm in ranges.csv: the ratios agree to a few per cent.
    const double a = std::stod(row.at("mean_test_ratio")), b = std::stod(other.at("mean_test_ratio"));
    EXPECT_NEAR(a, b, 0.005 + 0.05 * a) << key;
    if (row.at("anchors_rejected") != "0" && row.at("anchors_fused") != "0") ++with_rejections;
  }
  EXPECT_GT(compared, 100u);
  EXPECT_GT(with_rejections, 0u);  // else this test would not tell the two meanings apart
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace uwb
