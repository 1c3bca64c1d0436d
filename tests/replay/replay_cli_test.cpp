// End-to-end tests of `uwbctl replay`: the real binary, run as a process on temporary files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "sdk/csv/csv_reader.h"
#include "sdk/csv/csv_writer.h"
#include "sdk/synth/range_log_synth.h"
#include "tests/replay/uwbctl_runner.h"

namespace uwb {
namespace {

const std::string kSampleDir = UWB_SAMPLE_DIR;
const std::string kHeader =
    "t_ns,tag,x,y,z,cov_xx,cov_xy,cov_xz,cov_yy,cov_yz,cov_zz,"
    "anchors_fused,anchors_rejected,nlos,mean_test_ratio,flags,vx,vy,vz";

struct PositionRow {
  int64_t t_ns = 0;
  std::string tag;
  double x = 0, y = 0, z = 0;
  double cov[6] = {};  // xx xy xz yy yz zz
  double fused = 0, rejected = 0, nlos = 0, ratio = 0, flags = 0;
};

// Reads POSITIONS.csv with the project's own strict reader (every column must be present).
std::vector<PositionRow> ReadPositions(const std::string& path) {
  static constexpr CsvColumn kSchema[] = {
      {"t_ns"},   {"tag"},    {"x"},      {"y"},           {"z"},         {"cov_xx"}, {"cov_xy"},
      {"cov_xz"}, {"cov_yy"}, {"cov_yz"}, {"cov_zz"},      {"anchors_fused"}, {"anchors_rejected"},
      {"nlos"},   {"mean_test_ratio"},   {"flags"},  {"vx"}, {"vy"},     {"vz"}};
  std::vector<PositionRow> rows;
  CsvReader r;
  EXPECT_TRUE(r.Open(path, kSchema)) << r.error().ToString();
  while (r.Next()) {
    PositionRow p;
    bool ok = r.GetInt64(0, &p.t_ns);
    p.tag = std::string(r.Field(1));
    ok = ok && r.GetDouble(2, &p.x) && r.GetDouble(3, &p.y) && r.GetDouble(4, &p.z);
    for (size_t i = 0; i < 6; ++i) ok = ok && r.GetDouble(5 + i, &p.cov[i]);
    ok = ok && r.GetDouble(11, &p.fused) && r.GetDouble(12, &p.rejected) && r.GetDouble(13, &p.nlos) &&
         r.GetDouble(14, &p.ratio) && r.GetDouble(15, &p.flags);
    EXPECT_TRUE(ok) << r.error().ToString();
    rows.push_back(p);
  }
  EXPECT_FALSE(r.has_error()) << r.error().ToString();
  return rows;
}

using Truth = std::map<std::pair<int64_t, std::string>, std::array<double, 3>>;

Truth ReadTruth(const std::string& path) {
  static constexpr CsvColumn kSchema[] = {{"t_ns"}, {"tag"}, {"x"}, {"y"}, {"z"}};
  Truth truth;
  CsvReader r;
  EXPECT_TRUE(r.Open(path, kSchema)) << r.error().ToString();
  while (r.Next()) {
    int64_t t = 0;
    std::array<double, 3> p{};
    EXPECT_TRUE(r.GetInt64(0, &t) && r.GetDouble(2, &p[0]) && r.GetDouble(3, &p[1]) && r.GetDouble(4, &p[2]));
    truth[{t, std::string(r.Field(1))}] = p;
  }
  return truth;
}

struct ErrorStats {
  size_t n = 0;
  double mean_2d = 0, mean_3d = 0, max_2d = 0;
};

// Errors of rows whose time (seconds from `t0_ns`) lies in [from_s, to_s).
ErrorStats Errors(const std::vector<PositionRow>& rows, const Truth& truth, int64_t t0_ns, double from_s,
                  double to_s) {
  ErrorStats e;
  for (const PositionRow& p : rows) {
    const double t_s = double(p.t_ns - t0_ns) * 1e-9;
    if (t_s < from_s || t_s >= to_s) continue;
    const auto it = truth.find({p.t_ns, p.tag});
    EXPECT_NE(it, truth.end()) << "no truth for t_ns " << p.t_ns;
    if (it == truth.end()) continue;
    const double dx = p.x - it->second[0], dy = p.y - it->second[1], dz = p.z - it->second[2];
    const double e2 = std::hypot(dx, dy);
    e.mean_2d += e2;
    e.mean_3d += std::sqrt(dx * dx + dy * dy + dz * dz);
    e.max_2d = std::max(e.max_2d, e2);
    ++e.n;
  }
  if (e.n) {
    e.mean_2d /= double(e.n);
    e.mean_3d /= double(e.n);
  }
  return e;
}

std::string FirstLine(const std::string& path) {
  const std::string text = ReadFile(path);
  return text.substr(0, text.find('\n'));
}

constexpr int64_t kSampleT0 = 1'000'000'000;

// The shipped sample (sdk/synth PaperRoomScenario: 60 s at 10 Hz, 5 cm range noise, 2 % NLOS,
// 0.5 % outliers, anchor 0x05 behind a wall 20-30 s, only 0x02/0x03 heard 40-46 s).
TEST(ReplayCliTest, SampleReplaysWithBoundedError) {
  TempDir dir("sample");
  const std::string out = dir.File("positions.csv");
  const ProcessResult r = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", out},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("uwbctl replay: 2774 rows (2774 used, 0 bad), 1 tags, 600 epochs"), std::string::npos)
      << r.err;
  EXPECT_EQ(FirstLine(out), kHeader);
  const std::vector<PositionRow> rows = ReadPositions(out);
  const Truth truth = ReadTruth(kSampleDir + "/truth.csv");
  // One row per epoch once the tag has a fix: the first round already gives a multilateration fix.
  // The window estimator drops a few fixes of the two-anchor stretch (40-46 s, 3-D) whose sigma
  // grows beyond lost_max_sigma_m (a fix that says nothing is not reported).
  ASSERT_GE(rows.size(), 590u);
  ASSERT_LE(rows.size(), 600u);
  for (size_t i = 1; i < rows.size(); ++i) ASSERT_GT(rows[i].t_ns, rows[i - 1].t_ns);
  for (const PositionRow& p : rows) {
    EXPECT_EQ(p.tag, "tag0");
    EXPECT_GT(p.cov[0], 0);
    EXPECT_GT(p.cov[3], 0);
    EXPECT_GT(p.cov[5], 0);
    EXPECT_TRUE(static_cast<uint32_t>(p.flags) & 1u) << "kTrackHasFix";
    EXPECT_LE(p.fused + p.rejected, 5);
  }
  // Bounds: the sample's ranges have sigma 5 cm; with the paper's anchors (heights 0.9-3.0 m, HDOP
  // about 1, VDOP 2-3 at z = 1.2 m) a filter that fuses them well gets a few cm horizontally and about
  // 0.1 m vertically. Measured with the default settings: mean 2D 0.066-0.072 m, mean 3D
  // 0.107-0.127 m (two tracker revisions), wall stretch mean 2D 0.12 m, two-anchor stretch max 2D
  // 0.57 m. The bounds leave about 50 % margin for
  // a retuned estimator and still fail for a worse one: without the gate (gate_sigma = 1000) mean 3D
  // is 0.55 m; without NLOS handling (nlos_*_db = 99/100) the wall stretch mean 2D is 0.25 m.
  const ErrorStats all = Errors(rows, truth, kSampleT0, 0, 1e9);
  EXPECT_EQ(all.n, rows.size());
  EXPECT_LT(all.mean_2d, 0.12);
  EXPECT_LT(all.mean_3d, 0.20);
  // The wall-biased stretch: anchor 0x05 reads 0.45 m long for 10 s.
  const ErrorStats wall = Errors(rows, truth, kSampleT0, 20, 30);
  EXPECT_LT(wall.mean_2d, 0.20);
  // Two anchors for 6 s: no divergence (a 3D fix from two ranges is a circle; walking at 0.7 m/s the
  // tag moves 4 m in that time), and an honest covariance that grows while it lasts.
  const ErrorStats two = Errors(rows, truth, kSampleT0, 40, 46);
  EXPECT_LT(two.max_2d, 1.0);
  // (The largest covariance of the stretch: the window estimator drops the fixes whose sigma
  // exceeds lost_max_sigma_m, so the last ones may be missing.)
  double var_before = 0, var_max = 0;
  int n_before = 0, n_stretch = 0;
  for (const PositionRow& p : rows) {
    const double t_s = double(p.t_ns - kSampleT0) * 1e-9;
    if (t_s >= 35 && t_s < 40) var_before += p.cov[0] + p.cov[3], ++n_before;
    if (t_s >= 40 && t_s < 46) var_max = std::max(var_max, p.cov[0] + p.cov[3]), ++n_stretch;
  }
  ASSERT_GT(n_before, 0);
  ASSERT_GT(n_stretch, 0);
  EXPECT_GT(var_max, 2 * var_before / n_before);
}

// Both estimators and the offline smoother on the shipped sample: the same CSV format, one row per
// epoch once there is a fix, bounded errors; the smoother (later ranges too) no worse than causal.
TEST(ReplayCliTest, EstimatorChoiceAndSmoother) {
  TempDir dir("estimators");
  const Truth truth = ReadTruth(kSampleDir + "/truth.csv");
  ErrorStats stats[3];
  size_t counts[3] = {};
  const std::vector<std::vector<std::string>> extra = {{"--estimator", "ekf"}, {"--estimator", "window"},
                                                       {"--estimator", "window", "--smooth"}};
  for (size_t i = 0; i < extra.size(); ++i) {
    const std::string out = dir.File("positions" + std::to_string(i) + ".csv");
    std::vector<std::string> args = {"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", out};
    args.insert(args.end(), extra[i].begin(), extra[i].end());
    const ProcessResult r = RunUwbctl(args, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(FirstLine(out), kHeader);
    const std::vector<PositionRow> rows = ReadPositions(out);
    ASSERT_GE(rows.size(), 590u);
    for (size_t k = 1; k < rows.size(); ++k) ASSERT_GT(rows[k].t_ns, rows[k - 1].t_ns);
    stats[i] = Errors(rows, truth, kSampleT0, 2, 1e9);
    counts[i] = rows.size();
  }
  std::printf("sample mean 2D: ekf %.3f window %.3f smooth %.3f; max 2D %.3f %.3f %.3f\n", stats[0].mean_2d,
              stats[1].mean_2d, stats[2].mean_2d, stats[0].max_2d, stats[1].max_2d, stats[2].max_2d);
  EXPECT_LT(stats[1].mean_2d, 0.12);
  EXPECT_LT(stats[1].max_2d, 1.0);
  EXPECT_EQ(counts[1], counts[2]);
  EXPECT_LE(stats[2].mean_2d, stats[1].mean_2d);
  // Usage errors name the option.
  const ProcessResult bad = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                       kSampleDir + "/ranges.csv", "--out", dir.File("x.csv"), "--estimator", "kalman"},
                                      dir.path());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--estimator must be 'ekf' or 'window'"), std::string::npos) << bad.err;
  const ProcessResult ekf_smooth = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                              kSampleDir + "/ranges.csv", "--out", dir.File("y.csv"), "--estimator",
                                              "ekf", "--smooth"},
                                             dir.path());
  EXPECT_NE(ekf_smooth.exit_code, 0);
  EXPECT_NE(ekf_smooth.err.find("--smooth needs --estimator window"), std::string::npos) << ekf_smooth.err;
}

TEST(ReplayCliTest, FixedHeightMode) {
  TempDir dir("fixed");
  const std::string out = dir.File("positions.csv");
  const ProcessResult r = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", out, "--fixed-height", "1.2"},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<PositionRow> rows = ReadPositions(out);
  ASSERT_GE(rows.size(), 595u);
  for (const PositionRow& p : rows) {
    ASSERT_DOUBLE_EQ(p.z, 1.2);
    ASSERT_EQ(p.cov[2], 0);  // xz
    ASSERT_EQ(p.cov[4], 0);  // yz
    ASSERT_EQ(p.cov[5], 0);  // zz
    ASSERT_TRUE(static_cast<uint32_t>(p.flags) & 2u) << "kTrackFixedHeight";
  }
  // With the height known the horizontal error drops (measured mean 0.05 m).
  const ErrorStats all = Errors(rows, ReadTruth(kSampleDir + "/truth.csv"), kSampleT0, 0, 1e9);
  EXPECT_LT(all.mean_2d, 0.08);
}

TEST(ReplayCliTest, FilterTomlSelectsFixedHeightAndPowerCorrection) {
  TempDir dir("toml");
  const std::string toml = dir.Write("f.toml", "mode = \"fixed-height\"\nfixed_height_m = 1.2\npower_bias_correction = true\n");
  const std::string out = dir.File("positions.csv");
  const ProcessResult r = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", out, "--filter", toml},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<PositionRow> rows = ReadPositions(out);
  ASSERT_FALSE(rows.empty());
  for (const PositionRow& p : rows) ASSERT_DOUBLE_EQ(p.z, 1.2);
}

TEST(ReplayCliTest, BadTomlKeyStopsWithFileAndLine) {
  TempDir dir("badtoml");
  const std::string toml = dir.Write("f.toml", "gate_sigma = 4\nbogus = 1\n");
  const ProcessResult r = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", dir.File("p.csv"), "--filter", toml},
                                    dir.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(toml + ":2: unknown key 'bogus'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("p.csv")));
  const std::string wrong = dir.Write("w.toml", "accel_noise_mps2 = \"high\"\n");
  const ProcessResult w = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                     kSampleDir + "/ranges.csv", "--out", dir.File("p.csv"), "--filter", wrong},
                                    dir.path());
  EXPECT_EQ(w.exit_code, 2);
  EXPECT_NE(w.err.find(wrong + ":1: accel_noise_mps2: expected a number, got a string"), std::string::npos) << w.err;
}

const char kAnchors[] = "id,x,y,z\nA1,0,0,2.5\nA2,6,0,2.5\nA3,6,6,2.5\nA4,0,6,0.5\n";

// Three good rows, then `bad` on line 5, then a good one.
std::string RangesWith(const std::string& bad) {
  return "t_ns,tag,anchor,range_m,rx_dbm,fp_dbm\n"
         "1000,t1,A1,3.0,-70,-72\n"
         "1000,t1,A2,3.1,-70,-72\n"
         "2000,t1,A3,3.2,-70,-72\n" +
         bad + "\n3000,t1,A4,3.3,-70,-72\n";
}

TEST(ReplayCliTest, EachBadRowKindStopsWithFileLineReason) {
  struct Case {
    const char* row;
    const char* message;  // after "RANGES:5: "
  };
  const Case cases[] = {
      {"2500,t1,A9,3.0,-70,-72", "anchor: unknown anchor 'A9'"},
      {"2500,t1,A1,abc,-70,-72", "range_m: not a number 'abc'"},
      {"2500,t1,A1,-3.0,-70,-72", "range_m: range -3.0 m outside [-0.5, 1000] m"},
      {"2500,t1,A1,5000,-70,-72", "range_m: range 5000 m outside [-0.5, 1000] m"},
      {"1500,t1,A1,3.0,-70,-72", "t_ns: time goes backwards for tag 't1' (1500 < 2000)"},
      {"2500,t1,A1,3.0,-70", "expected 6 fields, found 5"},
      {"2500,t1,A1,3.0,-70,-72,9", "expected 6 fields, found 7"},
      {"2.5e3,t1,A1,3.0,-70,-72", "t_ns: not an integer '2.5e3'"},
      {"2500,,A1,3.0,-70,-72", "tag: empty tag id"},
      {"2500,t1,A1,3.0,-70,+85", "fp_dbm: power +85 dBm outside [-200, 30] dBm"},
      {"2500,t1,A1,3.0,x,-72", "rx_dbm: not a number 'x'"},
  };
  for (const Case& c : cases) {
    TempDir dir("badrow");
    const std::string anchors = dir.Write("anchors.csv", kAnchors);
    const std::string ranges = dir.Write("ranges.csv", RangesWith(c.row));
    const std::string out = dir.File("p.csv");
    const ProcessResult r = RunUwbctl({"replay", "--anchors", anchors, "--ranges", ranges, "--out", out}, dir.path());
    EXPECT_EQ(r.exit_code, 2) << c.row << "\n" << r.err;
    EXPECT_NE(r.err.find(ranges + ":5: " + c.message), std::string::npos) << c.row << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << "a failed run leaves no output";
  }
}

TEST(ReplayCliTest, SkipBadCountsByReason) {
  TempDir dir("skip");
  const std::string anchors = dir.Write("anchors.csv", kAnchors);
  std::string text = "t_ns,tag,anchor,range_m\n";
  // A tag at (3, 3, 1): true ranges sqrt(9+9+2.25) = 4.5 to A1..A3 and sqrt(18+0.25) to A4.
  const double r_top = std::sqrt(9 + 9 + 2.25), r_low = std::sqrt(9 + 9 + 0.25);
  for (int k = 0; k < 50; ++k) {
    const std::string t = std::to_string(1'000'000'000LL + k * 100'000'000LL);
    for (const char* a : {"A1", "A2", "A3"}) text += t + ",t1," + a + "," + std::to_string(r_top) + "\n";
    text += t + ",t1,A4," + std::to_string(r_low) + "\n";
    if (k == 10) text += t + ",t1,A7,3.0\n";             // unknown_anchor
    if (k == 11) text += t + ",t1,A1,nope\n";            // not_a_number
    if (k == 12) text += t + ",t1,A1,1e6\n";             // bad_range
    if (k == 13) text += "1000,t1,A1,3.0\n";             // time_backwards
    if (k == 14) text += t + ",t1,A1\n";                 // field_count
    if (k == 15) text += t + ",t1,A7,3.0\n";             // unknown_anchor again
  }
  const std::string ranges = dir.Write("ranges.csv", text);
  const std::string out = dir.File("p.csv");
  const ProcessResult r =
      RunUwbctl({"replay", "--anchors", anchors, "--ranges", ranges, "--out", out, "--skip-bad"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("skipped 6 bad rows: field_count=1 not_a_number=1 unknown_anchor=2 bad_range=1 "
                       "time_backwards=1"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("first unknown_anchor: " + ranges + ":"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("206 rows (200 used, 6 bad), 1 tags, 50 epochs"), std::string::npos) << r.err;
  const std::vector<PositionRow> rows = ReadPositions(out);
  ASSERT_EQ(rows.size(), 50u);
  EXPECT_NEAR(rows.back().x, 3.0, 0.05);
  EXPECT_NEAR(rows.back().y, 3.0, 0.05);
  EXPECT_NEAR(rows.back().z, 1.0, 0.15);
}

TEST(ReplayCliTest, ManyTagsInterleaved) {
  TempDir dir("tags");
  SynthScenario s = PaperRoomScenario();
  s.tags = 3;
  s.duration_s = 20;
  s.walls.clear();
  s.sparse.clear();
  {
    CsvWriter a, rw, tw;
    ASSERT_TRUE(a.Open(dir.File("anchors.csv")) && rw.Open(dir.File("ranges.csv")) && tw.Open(dir.File("truth.csv")));
    WriteSynthAnchors(s, &a);
    WriteSynthRanges(s, &rw, &tw);
    ASSERT_TRUE(a.Close() && rw.Close() && tw.Close());
  }
  const ProcessResult r = RunUwbctl({"replay", "--anchors", dir.File("anchors.csv"), "--ranges",
                                     dir.File("ranges.csv"), "--out", dir.File("p.csv")},
                                    dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find(", 3 tags, 600 epochs"), std::string::npos) << r.err;
  const std::vector<PositionRow> rows = ReadPositions(dir.File("p.csv"));
  const Truth truth = ReadTruth(dir.File("truth.csv"));
  std::map<std::string, std::vector<PositionRow>> by_tag;
  for (const PositionRow& p : rows) by_tag[p.tag].push_back(p);
  ASSERT_EQ(by_tag.size(), 3u);
  for (const auto& [tag, list] : by_tag) {
    EXPECT_GE(list.size(), 195u) << tag;
    for (size_t i = 1; i < list.size(); ++i) ASSERT_GT(list[i].t_ns, list[i - 1].t_ns) << tag;
    const ErrorStats e = Errors(list, truth, s.start_t_ns, 0, 1e9);
    EXPECT_LT(e.mean_3d, 0.20) << tag;  // same bound as the sample (same noise, no wall stretch)
  }
}

// Writes the paper-room scenario with another seed into `dir`.
void WriteSeededSample(const TempDir& dir, uint64_t seed) {
  SynthScenario s = PaperRoomScenario();
  s.seed = seed;
  CsvWriter a, rw, tw;
  ASSERT_TRUE(a.Open(dir.File("anchors.csv")) && rw.Open(dir.File("ranges.csv")) && tw.Open(dir.File("truth.csv")));
  WriteSynthAnchors(s, &a);
  WriteSynthRanges(s, &rw, &tw);
  ASSERT_TRUE(a.Close() && rw.Close() && tw.Close());
}

// The shipped sample is one draw; the same scenario with other seeds must be as good in
// fixed-height mode (measured mean 2D 0.044-0.048 m over seeds 1-8).
TEST(ReplayCliTest, FixedHeightAccurateAcrossSeeds) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    TempDir dir("seed");
    WriteSeededSample(dir, seed);
    const ProcessResult r = RunUwbctl({"replay", "--anchors", dir.File("anchors.csv"), "--ranges",
                                       dir.File("ranges.csv"), "--out", dir.File("p.csv"), "--fixed-height", "1.2"},
                                      dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::vector<PositionRow> rows = ReadPositions(dir.File("p.csv"));
    const Truth truth = ReadTruth(dir.File("truth.csv"));
    const ErrorStats all = Errors(rows, truth, kSampleT0, 0, 1e9);
    EXPECT_GE(all.n, 595u) << "seed " << seed;
    EXPECT_LT(all.mean_2d, 0.08) << "seed " << seed;
    EXPECT_LT(Errors(rows, truth, kSampleT0, 40, 46).max_2d, 0.5) << "seed " << seed;
  }
}

// 3D mode across seeds with a two-anchor stretch (40-46 s): the track must neither settle on the
// mirror solution above the anchors nor leave the horizontal error above 1 m.
TEST(ReplayCliTest, ThreeDSurvivesTwoAnchorStretchAcrossSeeds) {
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    TempDir dir("seed3d");
    WriteSeededSample(dir, seed);
    const ProcessResult r = RunUwbctl({"replay", "--anchors", dir.File("anchors.csv"), "--ranges",
                                       dir.File("ranges.csv"), "--out", dir.File("p.csv")},
                                      dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::vector<PositionRow> rows = ReadPositions(dir.File("p.csv"));
    const Truth truth = ReadTruth(dir.File("truth.csv"));
    // Mean over the whole run, z included (weak with these anchors): 0.12-0.20 m over the seeds.
    EXPECT_LT(Errors(rows, truth, kSampleT0, 0, 1e9).mean_3d, 0.22) << "seed " << seed;
    EXPECT_LT(Errors(rows, truth, kSampleT0, 40, 46).max_2d, 1.0) << "seed " << seed;
    EXPECT_LT(Errors(rows, truth, kSampleT0, 50, 60).mean_3d, 0.25) << "seed " << seed << " (after the stretch)";
  }
}

TEST(ReplayCliTest, MissingFilesAndBadHeaders) {
  TempDir dir("files");
  const std::string anchors = dir.Write("anchors.csv", kAnchors);
  const std::string ranges = dir.Write("ranges.csv", RangesWith("2500,t1,A1,3.0,-70,-72"));
  {
    const ProcessResult r = RunUwbctl({"replay", "--anchors", dir.File("none.csv"), "--ranges", ranges, "--out",
                                       dir.File("p.csv")},
                                      dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find(dir.File("none.csv") + ": cannot open: No such file or directory"), std::string::npos) << r.err;
  }
  {
    const std::string bad = dir.Write("bad.csv", "t_ns,tag,anchor,range\n1,t,A1,2\n");
    const ProcessResult r =
        RunUwbctl({"replay", "--anchors", anchors, "--ranges", bad, "--out", dir.File("p.csv")}, dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find(bad + ":1: header: unknown column 'range'"), std::string::npos) << r.err;
  }
  {
    const std::string dup = dir.Write("dup.csv", "id,x,y,z\nA1,0,0,1\nA1,1,1,1\n");
    const ProcessResult r =
        RunUwbctl({"replay", "--anchors", dup, "--ranges", ranges, "--out", dir.File("p.csv")}, dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find(dup + ":3: id: duplicate anchor id 'A1'"), std::string::npos) << r.err;
  }
  {
    const ProcessResult r = RunUwbctl(
        {"replay", "--anchors", anchors, "--ranges", ranges, "--out", dir.File("no/such/dir/p.csv")}, dir.path());
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_NE(r.err.find("cannot create"), std::string::npos) << r.err;
  }
  {
    const ProcessResult r = RunUwbctl({"replay", "--anchors", anchors, "--ranges", ranges}, dir.path());
    EXPECT_EQ(r.exit_code, 1) << "usage error: --out is required";
    EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  }
}


std::string ReadWhole(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// Golden replay: the fixed sample log through each estimator gives exactly the CSV in
// tests/replay/golden/. A deliberate numerical change regenerates the files in the same commit
// (UWB_UPDATE_GOLDEN=1 ctest -R replay_cli_test), so numeric drift shows up in review.
TEST(ReplayCliTest, GoldenReplayIsUnchanged) {
  TempDir dir("golden");
  const bool update = std::getenv("UWB_UPDATE_GOLDEN") != nullptr;
  for (const char* estimator : {"ekf", "window"}) {
    const std::string out = dir.File(std::string("positions-") + estimator + ".csv");
    const ProcessResult r = RunUwbctl({"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                       kSampleDir + "/ranges.csv", "--out", out, "--estimator", estimator, "-q"},
                                      dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string golden_path = std::string(UWB_GOLDEN_DIR) + "/paper-room-" + estimator + ".csv";
    const std::string got = ReadWhole(out);
    if (update) {
      std::ofstream(golden_path, std::ios::binary) << got;
      continue;
    }
    const std::string want = ReadWhole(golden_path);
    ASSERT_FALSE(want.empty()) << golden_path << " missing: run with UWB_UPDATE_GOLDEN=1";
    if (got == want) continue;
    // Name the first line that differs.
    std::istringstream a(got), b(want);
    std::string la, lb;
    int line = 0;
    while (true) {
      ++line;
      const bool ga = static_cast<bool>(std::getline(a, la));
      const bool gb = static_cast<bool>(std::getline(b, lb));
      if (!ga && !gb) break;
      if (la != lb || ga != gb) {
        ADD_FAILURE() << estimator << ": line " << line << " differs from " << golden_path << "\n  got:  " << la
                      << "\n  want: " << lb;
        break;
      }
    }
  }
}

// --bounds refuses fixes outside the site: a box that excludes the sample's path gives no row
// there, and a malformed box is a usage error naming the option.
TEST(ReplayCliTest, BoundsOption) {
  TempDir dir("bounds");
  const std::string all = dir.File("all.csv"), boxed = dir.File("boxed.csv");
  const std::vector<std::string> base = {"replay", "--anchors", kSampleDir + "/anchors.csv", "--ranges",
                                         kSampleDir + "/ranges.csv", "--estimator", "ekf", "-q", "--out"};
  std::vector<std::string> args = base;
  args.push_back(all);
  ASSERT_EQ(RunUwbctl(args, dir.path()).exit_code, 0);
  args = base;
  args.insert(args.end(), {boxed, "--bounds", "0,0,4,8"});  // the west half of the room only
  const ProcessResult r = RunUwbctl(args, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<PositionRow> rows_all = ReadPositions(all), rows_boxed = ReadPositions(boxed);
  size_t east_all = 0;
  for (const PositionRow& p : rows_all) east_all += p.x > 5.0;
  size_t east_boxed = 0;
  for (const PositionRow& p : rows_boxed) east_boxed += p.x > 4.0 + 0.31;
  EXPECT_GT(east_all, 50u);
  EXPECT_EQ(east_boxed, 0u);  // kept within bounds_margin_m (0.3 m) of the box
  args = base;
  args.insert(args.end(), {dir.File("bad.csv"), "--bounds", "0,0,4"});
  const ProcessResult bad = RunUwbctl(args, dir.path());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--bounds"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace uwb
