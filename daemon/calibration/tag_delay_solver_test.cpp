#include "daemon/calibration/tag_delay_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/time/device_time.h"
#include "daemon/calibration/calibration_test_util.h"

namespace uwb::calibration {
namespace {

using testing::ExactSynth;

constexpr BoardId kTag = 900;

// Six anchors on the walls of a 10 x 8 m room at 2.0..2.8 m (calibrated: delay error 0).
std::vector<SynthBoard> Anchors() {
  return {{101, {0, 0, 2.5}, 0},  {102, {10, 0, 2.8}, 0}, {103, {10, 8, 2.2}, 0},
          {104, {0, 8, 2.6}, 0},  {105, {5, 0, 2.0}, 0},  {106, {5, 8, 2.4}, 0}};
}

std::vector<TagAnchor> Survey(const std::vector<SynthBoard>& anchors) {
  std::vector<TagAnchor> s;
  for (const SynthBoard& a : anchors) s.push_back({a.id, a.position_m});
  return s;
}

// The tag's ranges to the anchors, the tag truly at `truth` with delay error `d`: the anchor
// solver's synthetic ranges (same model, power bias included) keeping the tag's pairs only.
std::vector<TagRange> TagRanges(const std::vector<SynthBoard>& anchors, const Eigen::Vector3d& truth, double d,
                                const SynthOptions& o) {
  std::vector<SynthBoard> all = anchors;
  all.push_back({kTag, truth, d});
  std::vector<TagRange> out;
  for (const RangeSample& s : SynthesizeRanges(all, o)) {
    if (s.a != kTag && s.b != kTag) continue;
    for (uint32_t k = 0; k < s.rounds; ++k) out.push_back({s.a == kTag ? s.b : s.a, s.range_m, s.rx_dbm});
  }
  return out;
}

TEST(TagDelaySolver, ExactDataRecoversTheExactDelay) {
  const Eigen::Vector3d p(3.2, 4.1, 1.0);
  for (double d : {-60.0, -7.0, 0.0, 23.0, 80.0}) {
    SynthOptions o = ExactSynth(3);
    o.rounds = 10;
    Result<TagDelayResult> r = SolveTagDelay(kTag, p, 16385, TagRanges(Anchors(), p, d, o), Survey(Anchors()));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_NEAR(r->delay_error_ticks, d, 1e-6);
    EXPECT_EQ(r->proposed_register_ticks, uint16_t(std::lround(16385 + d / 2)));
    EXPECT_FALSE(r->inconsistent) << r->note;
    EXPECT_EQ(r->anchors.size(), 6u);
    EXPECT_EQ(r->ranges, 60);
    for (const TagAnchorResidual& a : r->anchors) EXPECT_NEAR(a.residual_m, 0, 1e-9);
  }
}

TEST(TagDelaySolver, NoisyDataStaysInsideTheStatedStandardError) {
  TagDelayOptions opt;
  opt.delay.survey_sigma_m = 0;  // the synthetic survey is exact
  opt.delay.pairs.model_sigma_m = 0.0005;
  double sum_z2 = 0;
  int n = 0, beyond3 = 0, flagged = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    SynthOptions o;
    o.seed = seed;
    o.rounds = 100;  // 10 s at 10 Hz
    o.noise_min_m = 0.02;
    o.noise_max_m = 0.06;
    const Eigen::Vector3d p(1.5 + 0.1 * double(seed % 50), 2 + 0.07 * double(seed % 40), 1.2);
    const double d = -40.0 + double(seed % 80);
    Result<TagDelayResult> r = SolveTagDelay(kTag, p, 16385, TagRanges(Anchors(), p, d, o), Survey(Anchors()), opt);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_GT(r->sigma_ticks, 0);
    const double z = (r->delay_error_ticks - d) / r->sigma_ticks;
    sum_z2 += z * z;
    ++n;
    beyond3 += std::fabs(z) > 3;
    flagged += r->inconsistent;
    EXPECT_LT(r->sigma_ticks, 2.0) << "600 ranges of 2..6 cm";
  }
  const double rms_z = std::sqrt(sum_z2 / n);
  std::printf("tag delay: rms z %.2f over %d runs, %d beyond 3 sigma, %d flagged\n", rms_z, n, beyond3, flagged);
  EXPECT_LT(rms_z, 1.3) << "errors larger than the stated standard error";
  EXPECT_GT(rms_z, 0.5) << "a standard error far larger than the errors says nothing";
  EXPECT_LE(beyond3, 1);
  EXPECT_LE(flagged, 2) << "consistent data flagged inconsistent (p = 1e-3 per run)";
}

TEST(TagDelaySolver, ATagAwayFromThePointIsFlaggedNotAbsorbed) {
  const Eigen::Vector3d said(3.2, 4.1, 1.0);
  for (const Eigen::Vector3d& off : {Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d(0, -0.3, 0), Eigen::Vector3d(0.2, 0.2, 0)}) {
    SynthOptions o;
    o.seed = 11;
    o.rounds = 100;
    Result<TagDelayResult> r = SolveTagDelay(kTag, said, 16385, TagRanges(Anchors(), said + off, 20, o), Survey(Anchors()));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(r->inconsistent) << "offset " << off.transpose() << ": chi2 " << r->chi2 << " limit " << r->chi2_limit;
    EXPECT_NE(r->note.find("tag moved or wrong point"), std::string::npos) << r->note;
  }
  // And the same tag at the point it is said to be at is not.
  SynthOptions o;
  o.seed = 11;
  o.rounds = 100;
  Result<TagDelayResult> r = SolveTagDelay(kTag, said, 16385, TagRanges(Anchors(), said, 20, o), Survey(Anchors()));
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->inconsistent) << r->note;
  EXPECT_NEAR(r->delay_error_ticks, 20, 3 * r->sigma_ticks);
}

TEST(TagDelaySolver, TooFewAnchorsOrRangesAreRefusedByName) {
  const Eigen::Vector3d p(3.2, 4.1, 1.0);
  const std::vector<SynthBoard> all = Anchors();
  const std::vector<SynthBoard> two(all.begin(), all.begin() + 2);
  SynthOptions o = ExactSynth(1);
  o.rounds = 50;
  Result<TagDelayResult> r = SolveTagDelay(kTag, p, 16385, TagRanges(two, p, 10, o), Survey(Anchors()));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(r.status().message()).find("too few anchors"), std::string::npos) << r.status().ToString();
  EXPECT_NE(std::string(r.status().message()).find("2 anchor(s)"), std::string::npos) << r.status().ToString();

  o.rounds = 2;  // 12 ranges
  r = SolveTagDelay(kTag, p, 16385, TagRanges(Anchors(), p, 10, o), Survey(Anchors()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("too few ranges: 12"), std::string::npos) << r.status().ToString();

  // Ranges to boards the survey does not know do not count as anchors.
  o.rounds = 50;
  r = SolveTagDelay(kTag, p, 16385, TagRanges(Anchors(), p, 10, o), Survey(two));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("too few anchors"), std::string::npos);
}

TEST(TagDelaySolver, ChiSquareQuantileMatchesTables) {
  EXPECT_NEAR(ChiSquareQuantile(1, 0.05), 3.84, 0.1);
  EXPECT_NEAR(ChiSquareQuantile(5, 1e-3), 20.52, 0.3);
  EXPECT_NEAR(ChiSquareQuantile(10, 0.01), 23.21, 0.2);
}

}  // namespace
}  // namespace uwb::calibration
