#include "daemon/calibration/antenna_delay_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "daemon/calibration/calibration_test_util.h"

namespace uwb::calibration {
namespace {

using testing::ExactSynth;
using testing::RandomBoards;

std::vector<SurveyBoard> SurveyOf(const std::vector<SynthBoard>& boards) {
  std::vector<SurveyBoard> s;
  for (const SynthBoard& b : boards) s.push_back({b.id, b.position_m, 16385, std::nullopt});
  return s;
}

const BoardDelay& Find(const DelayCalibration& c, BoardId id) {
  for (const BoardDelay& b : c.boards) {
    if (b.id == id) return b;
  }
  ADD_FAILURE() << "no result for board " << id;
  return c.boards.front();
}

TEST(AntennaDelaySolver, ExactDataRecoversExactDelays) {
  for (int n : {4, 5, 9, 16, 30}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      const auto boards = RandomBoards(n, seed * 100 + uint64_t(n));
      const auto ranges = SynthesizeRanges(boards, ExactSynth(seed));
      Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(boards));
      ASSERT_TRUE(c.ok()) << c.status().ToString();
      EXPECT_TRUE(c->complete) << "n=" << n << " seed=" << seed;
      for (const SynthBoard& b : boards) {
        const BoardDelay& r = Find(*c, b.id);
        ASSERT_TRUE(r.estimated);
        EXPECT_NEAR(r.delay_error_ticks, b.delay_error_ticks, 1e-6) << "n=" << n << " seed=" << seed;
        EXPECT_EQ(r.flags & ~uint32_t{kFlagLowConfidence}, 0u) << FlagNames(r.flags);  // 4 boards: sigma > 3 ticks
        EXPECT_EQ(r.proposed_register_ticks, uint16_t(std::lround(16385 + b.delay_error_ticks / 2)));
      }
    }
  }
}

TEST(AntennaDelaySolver, NoisyDataStaysInsideTheStatedSigma) {
  DelayOptions o;
  o.survey_sigma_m = 0;  // the synthetic survey is exact
  o.pairs.model_sigma_m = 0.0005;
  double sum_z2 = 0;
  int count = 0, beyond3 = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    const auto boards = RandomBoards(6 + int(seed % 5), 7000 + seed);
    SynthOptions s;
    s.seed = seed;
    s.rounds = 20;
    s.noise_min_m = 0.02;
    s.noise_max_m = 0.06;
    Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), SurveyOf(boards), o);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    for (const SynthBoard& b : boards) {
      const BoardDelay& r = Find(*c, b.id);
      const double z = (r.delay_error_ticks - b.delay_error_ticks) / r.sigma_ticks;
      sum_z2 += z * z;
      beyond3 += std::fabs(z) > 3 ? 1 : 0;
      ++count;
    }
  }
  const double mean_z2 = sum_z2 / count;
  // Normalised squared errors average 1 when the sigma is right; 480 boards put the sample mean within
  // about +-0.2 of it (not independent: boards of one geometry share noise).
  std::printf("normalised squared error per dof: %.3f over %d boards, %d beyond the bound\n", mean_z2, count, beyond3);
  EXPECT_GT(mean_z2, 0.5);
  EXPECT_LT(mean_z2, 1.6);
  EXPECT_LE(beyond3, count / 50);
}

TEST(AntennaDelaySolver, TooFewBoardsAreNotObservable) {
  const auto boards = RandomBoards(2, 3);
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, ExactSynth(1)), SurveyOf(boards));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(c.status().message()).find("at least 3"), std::string::npos);
}

TEST(AntennaDelaySolver, UnobservableGroupOfADisconnectedGraphIsReportedWithItsBoards) {
  auto a = RandomBoards(3, 11);
  auto b = RandomBoards(2, 12);
  for (auto& x : b) x.id += 100;
  auto ranges = SynthesizeRanges(a, ExactSynth(1));
  const auto rb = SynthesizeRanges(b, ExactSynth(2));
  ranges.insert(ranges.end(), rb.begin(), rb.end());
  std::vector<SynthBoard> all = a;
  all.insert(all.end(), b.begin(), b.end());
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(all));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kDegenerate);
  const std::string m = c.status().message();
  EXPECT_NE(m.find("unconnected"), std::string::npos) << m;
  EXPECT_NE(m.find(BoardName(b[0].id)), std::string::npos) << m;
  EXPECT_NE(m.find(BoardName(b[1].id)), std::string::npos) << m;
}

TEST(AntennaDelaySolver, ObservableGroupsOfADisconnectedGraphAreSolvedAndTheSplitListed) {
  auto a = RandomBoards(3, 13);
  auto b = RandomBoards(4, 14);
  for (auto& x : b) x.id += 100;
  auto ranges = SynthesizeRanges(a, ExactSynth(1));
  const auto rb = SynthesizeRanges(b, ExactSynth(2));
  ranges.insert(ranges.end(), rb.begin(), rb.end());
  std::vector<SynthBoard> all = a;
  all.insert(all.end(), b.begin(), b.end());
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(all));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  bool listed = false;
  for (const std::string& p : c->problems) listed = listed || p.find("disconnected") != std::string::npos;
  EXPECT_TRUE(listed);
  for (const SynthBoard& x : all) EXPECT_NEAR(Find(*c, x.id).delay_error_ticks, x.delay_error_ticks, 1e-6);
}

TEST(AntennaDelaySolver, TagAtASurveyedPointAgainstCalibratedAnchors) {
  // Anchors calibrated (known d = 0), a tag held at a surveyed point: only tag-anchor ranges.
  auto anchors = RandomBoards(5, 15, 0);
  const SynthBoard tag{900, Eigen::Vector3d(4.0, 3.0, 1.0), 37.0};
  std::vector<SynthBoard> all = anchors;
  all.push_back(tag);
  std::vector<RangeSample> ranges;
  for (const RangeSample& r : SynthesizeRanges(all, ExactSynth(3))) {
    if (r.a == 900 || r.b == 900) ranges.push_back(r);
  }
  std::vector<SurveyBoard> survey = SurveyOf(all);
  for (size_t k = 0; k < anchors.size(); ++k) survey[k].known_delay_error_ticks = 0.0;
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, survey);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->complete);
  const BoardDelay& t = Find(*c, 900);
  ASSERT_TRUE(t.estimated);
  EXPECT_NEAR(t.delay_error_ticks, 37.0, 1e-6);
  EXPECT_EQ(t.proposed_register_ticks, 16385 + 19);  // round(37 / 2)
  for (const SynthBoard& x : anchors) {
    EXPECT_FALSE(Find(*c, x.id).estimated);
    EXPECT_TRUE(Find(*c, x.id).flags & kFlagFixed);
    EXPECT_EQ(Find(*c, x.id).proposed_register_ticks, 16385);
  }
}

TEST(AntennaDelaySolver, BipartiteGraphIsReported) {
  // A 4-cycle 1-2-3-4-1 without diagonals: d1 + t, d2 - t, d3 + t, d4 - t fits as well.
  const auto boards = RandomBoards(4, 5);
  std::vector<RangeSample> ranges;
  for (const RangeSample& s : SynthesizeRanges(boards, ExactSynth(1))) {
    const bool diagonal = (s.a == 101 && s.b == 103) || (s.a == 102 && s.b == 104);
    if (!diagonal) ranges.push_back(s);
  }
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(boards));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(c.status().message()).find("odd cycle"), std::string::npos);
}

TEST(AntennaDelaySolver, BoardThatNeverAnswersIsNamedAndNotEstimated) {
  auto boards = RandomBoards(6, 21);
  const auto ranges = SynthesizeRanges(boards, ExactSynth(3));
  auto survey = SurveyOf(boards);
  survey.push_back({999, Eigen::Vector3d(1, 2, 3), 16385, std::nullopt});
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, survey);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->complete);
  const BoardDelay& dead = Find(*c, 999);
  EXPECT_FALSE(dead.estimated);
  EXPECT_EQ(dead.flags & kFlagNoData, kFlagNoData);
  EXPECT_EQ(dead.proposed_register_ticks, dead.current_register_ticks);  // nothing changes for it
  bool named = false;
  for (const std::string& p : c->problems) named = named || p.find(BoardName(999)) != std::string::npos;
  EXPECT_TRUE(named);
  for (const SynthBoard& b : boards) EXPECT_NEAR(Find(*c, b.id).delay_error_ticks, b.delay_error_ticks, 1e-6);
}

TEST(AntennaDelaySolver, NanAndNegativeRangesAreRejectedAndNamed) {
  const auto boards = RandomBoards(5, 31);
  auto ranges = SynthesizeRanges(boards, ExactSynth(4));
  ranges.push_back({101, 102, std::numeric_limits<double>::quiet_NaN(), -80, 1});
  ranges.push_back({103, 104, -1.0, -80, 1});
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(boards));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->rejected_samples.size(), 2u);
  EXPECT_FALSE(c->complete);
  for (const SynthBoard& b : boards) EXPECT_NEAR(Find(*c, b.id).delay_error_ticks, b.delay_error_ticks, 1e-6);
}

TEST(AntennaDelaySolver, NlosPairIsRejectedNotAbsorbed) {
  const auto boards = RandomBoards(8, 41);
  SynthOptions s;
  s.seed = 5;
  s.rounds = 20;
  s.nlos_pairs = {{102, 105}};
  s.nlos_bias_m = 0.6;
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), SurveyOf(boards));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  for (const PairResidual& p : c->pairs) {
    if (p.a == 102 && p.b == 105) {
      EXPECT_EQ(p.weight, 0.0);
      EXPECT_NEAR(p.residual_m, 0.6, 0.08);
    }
  }
  EXPECT_TRUE(Find(*c, 102).flags & kFlagRejectedPairs);
  EXPECT_TRUE(Find(*c, 105).flags & kFlagRejectedPairs);
  for (const SynthBoard& b : boards) {
    const BoardDelay& r = Find(*c, b.id);
    EXPECT_FALSE(r.flags & kFlagSuspectPosition) << BoardName(b.id);
    EXPECT_NEAR(r.delay_error_ticks, b.delay_error_ticks, 3.0) << BoardName(b.id);
  }
}

TEST(AntennaDelaySolver, MovedAnchorIsFlaggedWithItsDisplacement) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const auto boards = RandomBoards(8, 500 + seed);
    SynthOptions s;
    s.seed = seed;
    s.rounds = 20;
    auto survey = SurveyOf(boards);
    const Eigen::Vector3d moved(0.3, -0.4, 0.0);  // 0.5 m: the survey says where it was
    survey[3].position_m = *survey[3].position_m - moved;
    Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), survey);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_FALSE(c->complete);
    const BoardDelay& r = Find(*c, boards[3].id);
    ASSERT_TRUE(r.flags & kFlagSuspectPosition) << "seed " << seed << " " << FlagNames(r.flags);
    ASSERT_TRUE(r.suspected_displacement_m.has_value());
    EXPECT_LT((*r.suspected_displacement_m - moved).head<2>().norm(), 0.1) << r.suspected_displacement_m->transpose();
    for (size_t i = 0; i < boards.size(); ++i) {
      if (i == 3) continue;
      const BoardDelay& o = Find(*c, boards[i].id);
      EXPECT_FALSE(o.flags & kFlagSuspectPosition) << "seed " << seed << " " << BoardName(o.id);
      EXPECT_NEAR(o.delay_error_ticks, boards[i].delay_error_ticks, 3.0) << "seed " << seed;
    }
  }
}

TEST(AntennaDelaySolver, MovedCornerAnchorOfASmallNetworkIsFlaggedAndLeftOut) {
  // Five boards, the moved one in a corner and moved away from all the others: most of the move
  // looks like a delay. It must still be flagged, and the others' delays solved without it.
  const std::vector<SynthBoard> boards = {{101, {0, 0, 2.5}, 12}, {102, {6, 0, 2.0}, -25}, {103, {0, 5, 2.8}, 30},
                                          {104, {5, 4, 1.0}, -8}, {105, {9, 8, 2.6}, 18}};
  const Eigen::Vector3d away = Eigen::Vector3d(0.35, 0.35, 0.0);  // 0.49 m, from the others' side
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    SynthOptions s;
    s.seed = seed;
    s.rounds = 50;
    auto survey = SurveyOf(boards);
    survey[4].position_m = *survey[4].position_m - away;
    Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), survey);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_FALSE(c->complete);
    EXPECT_TRUE(Find(*c, 105).flags & kFlagSuspectPosition) << "seed " << seed << " " << FlagNames(Find(*c, 105).flags);
    for (size_t i = 0; i < 4; ++i) {
      const BoardDelay& o = Find(*c, boards[i].id);
      EXPECT_FALSE(o.flags & kFlagSuspectPosition) << "seed " << seed << " " << BoardName(o.id);
      EXPECT_LT(std::fabs(o.delay_error_ticks - boards[i].delay_error_ticks), 4 * o.sigma_ticks + 1.0)
          << "seed " << seed << " " << BoardName(o.id);
    }
  }
}

TEST(AntennaDelaySolver, TwoNlosPairsOnDifferentBoardsFlagNoBoard) {
  const auto boards = RandomBoards(10, 43);
  SynthOptions s;
  s.seed = 9;
  s.rounds = 20;
  s.nlos_pairs = {{101, 104}, {106, 109}};
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), SurveyOf(boards));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  int rejected = 0;
  for (const PairResidual& p : c->pairs) rejected += p.weight <= 0 ? 1 : 0;
  EXPECT_EQ(rejected, 2);
  for (const SynthBoard& b : boards) {
    EXPECT_FALSE(Find(*c, b.id).flags & kFlagSuspectPosition) << BoardName(b.id);
    EXPECT_NEAR(Find(*c, b.id).delay_error_ticks, b.delay_error_ticks, 3.0) << BoardName(b.id);
  }
}

TEST(AntennaDelaySolver, RejectionThatWouldStrandABoardFallsBackToDownWeighting) {
  // Board 105 ranged only 101 and 102, and its link to 101 is NLOS: its two residuals split the bias,
  // Tukey would reject both and leave its delay undetermined.
  const auto boards = RandomBoards(5, 51);
  SynthOptions s = ExactSynth(2);
  s.nlos_pairs = {{101, 105}};
  s.nlos_bias_m = 0.6;
  std::vector<RangeSample> ranges;
  for (const RangeSample& r : SynthesizeRanges(boards, s)) {
    const bool to105 = r.a == 105 || r.b == 105;
    if (!to105 || r.a == 101 || r.b == 101 || r.a == 102 || r.b == 102) ranges.push_back(r);
  }
  Result<DelayCalibration> c = SolveAntennaDelays(ranges, SurveyOf(boards));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(Find(*c, 105).estimated);
  bool said = false;
  for (const std::string& p : c->problems) said = said || p.find("down-weighted") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(AntennaDelaySolver, BoardWithoutSurveyPositionIsNamed) {
  const auto boards = RandomBoards(5, 61);
  auto survey = SurveyOf(boards);
  survey[0].position_m.reset();
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, ExactSynth(1)), survey);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const BoardDelay& r = Find(*c, boards[0].id);
  EXPECT_FALSE(r.estimated);
  EXPECT_TRUE(r.flags & kFlagNoPosition);
  EXPECT_FALSE(c->complete);
  for (size_t i = 1; i < boards.size(); ++i) {
    EXPECT_NEAR(Find(*c, boards[i].id).delay_error_ticks, boards[i].delay_error_ticks, 1e-6);
  }
}

TEST(AntennaDelaySolver, RangesWithoutPowerAreFlagged) {
  const auto boards = RandomBoards(4, 71);
  SynthOptions s = ExactSynth(1);
  s.report_power = false;
  s.power_bias = false;
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, s), SurveyOf(boards));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  for (const BoardDelay& b : c->boards) EXPECT_TRUE(b.flags & kFlagNoPowerCorrection);
}

TEST(AntennaDelaySolver, DuplicateSurveyBoardIsAnError) {
  const auto boards = RandomBoards(4, 81);
  auto survey = SurveyOf(boards);
  survey.push_back(survey[0]);
  Result<DelayCalibration> c = SolveAntennaDelays(SynthesizeRanges(boards, ExactSynth(1)), survey);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(c.status().message()).find(BoardName(boards[0].id)), std::string::npos);
}

}  // namespace
}  // namespace uwb::calibration
