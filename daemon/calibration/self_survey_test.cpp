#include "daemon/calibration/self_survey.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <cstdio>
#include <limits>

#include "daemon/calibration/calibration_test_util.h"

namespace uwb::calibration {
namespace {

using testing::ExactSynth;
using testing::RandomBoards;

// Moves the true positions into the frame the constraints define: board 0 at x = y = 0, board 1 on +x,
// board 2 at y > 0. Delays zeroed (self-survey assumes calibrated boards).
std::vector<SynthBoard> InFrame(std::vector<SynthBoard> b) {
  // plus_y (board 2): the board farthest from the line of boards 0 and 1 (a well-conditioned frame).
  const Eigen::Vector2d l = (b[1].position_m - b[0].position_m).head<2>().normalized();
  size_t far = 2;
  double far_d = 0;
  for (size_t k = 2; k < b.size(); ++k) {
    const Eigen::Vector2d v = (b[k].position_m - b[0].position_m).head<2>();
    const double d = std::fabs(v.x() * l.y() - v.y() * l.x());
    if (d > far_d) {
      far_d = d;
      far = k;
    }
  }
  std::swap(b[2].position_m, b[far].position_m);
  std::swap(b[2].delay_error_ticks, b[far].delay_error_ticks);
  const Eigen::Vector3d o = b[0].position_m;
  const Eigen::Vector2d dx = (b[1].position_m - o).head<2>().normalized();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  r.topLeftCorner<2, 2>() << dx.x(), dx.y(), -dx.y(), dx.x();
  for (auto& x : b) {
    x.position_m = r * (x.position_m - Eigen::Vector3d(o.x(), o.y(), 0));
    x.delay_error_ticks = 0;
  }
  if (b[2].position_m.y() < 0) {
    for (auto& x : b) x.position_m.y() *= -1;
  }
  return b;
}

SurveyConstraints HeightsConstraints(const std::vector<SynthBoard>& b) {
  SurveyConstraints c;
  c.mode = SurveyMode::kHeightsKnown;
  c.origin = b[0].id;
  c.plus_x = b[1].id;
  c.plus_y = b[2].id;
  for (const SynthBoard& x : b) c.heights_m.push_back({x.id, x.position_m.z()});
  return c;
}

const BoardPosition& Find(const SelfSurvey& s, BoardId id) {
  for (const BoardPosition& b : s.boards) {
    if (b.id == id) return b;
  }
  ADD_FAILURE() << "no result for board " << id;
  return s.boards.front();
}

TEST(SelfSurvey, ExactDataRecoversExactPositionsHeightsKnown) {
  for (int n : {4, 6, 10, 20, 30}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      const auto boards = InFrame(RandomBoards(n, seed * 31 + uint64_t(n)));
      Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(boards, ExactSynth(seed)), {}, HeightsConstraints(boards));
      ASSERT_TRUE(s.ok()) << "n=" << n << " seed=" << seed << ": " << s.status().ToString();
      for (const SynthBoard& b : boards) {
        const BoardPosition& r = Find(*s, b.id);
        ASSERT_TRUE(r.estimated);
        EXPECT_LT((r.position_m - b.position_m).norm(), 1e-5) << "n=" << n << " seed=" << seed << " " << BoardName(b.id);
      }
    }
  }
}

TEST(SelfSurvey, ExactDataRecoversExactPositions3D) {
  // 5 boards in 3-D leave 1 redundant pair: random layouts are then often "coplanar within what the
  // ranges resolve" (the coplanar test), so the exact-recovery layouts start at 6.
  for (int n : {6, 8, 15, 30}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      auto boards = InFrame(RandomBoards(n, seed * 17 + uint64_t(n), 0, 20, 15, 0.3, 2.2));
      for (int k = 0; k < 3; ++k) boards[size_t(k)].position_m.z() = 2.8;  // frame anchors on the ceiling
      SurveyConstraints c;
      c.mode = SurveyMode::k3D;
      c.origin = boards[0].id;
      c.plus_x = boards[1].id;
      c.plus_y = boards[2].id;
      c.heights_m = {{boards[0].id, 2.8}};  // the others follow the origin's height
      c.others_below_frame_plane = true;
      Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(boards, ExactSynth(seed)), {}, c);
      ASSERT_TRUE(s.ok()) << "n=" << n << " seed=" << seed << ": " << s.status().ToString();
      EXPECT_TRUE(s->mirror_from_hint);
      for (const SynthBoard& b : boards) {
        EXPECT_LT((Find(*s, b.id).position_m - b.position_m).norm(), 1e-5) << "n=" << n << " seed=" << seed;
      }
    }
  }
}

TEST(SelfSurvey, KnownPositionsFixTheFrame) {
  const auto boards = RandomBoards(7, 91, 0);
  SurveyConstraints c;
  for (const SynthBoard& b : boards) c.heights_m.push_back({b.id, b.position_m.z()});
  for (int k : {0, 3, 5}) c.known_positions_m.push_back({boards[size_t(k)].id, boards[size_t(k)].position_m});
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(boards, ExactSynth(2)), {}, c);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  for (const SynthBoard& b : boards) EXPECT_LT((Find(*s, b.id).position_m - b.position_m).norm(), 1e-5);
  EXPECT_TRUE(Find(*s, boards[0].id).flags & kFlagFixed);
}

TEST(SelfSurvey, NoisyDataStaysInsideTheStatedCovariance) {
  SurveyOptions o;
  o.pairs.model_sigma_m = 0.0005;
  double sum = 0;
  int count = 0, beyond = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    const auto boards = InFrame(RandomBoards(6 + int(seed % 6), 9000 + seed));
    SynthOptions syn;
    syn.seed = seed;
    syn.rounds = 20;
    syn.noise_min_m = 0.02;
    syn.noise_max_m = 0.06;
    Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(boards, syn), {}, HeightsConstraints(boards), {}, o);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    for (const SynthBoard& b : boards) {
      const BoardPosition& r = Find(*s, b.id);
      if (!(r.covariance_m2(0, 0) > 0) || !(r.covariance_m2(1, 1) > 0)) continue;  // origin
      const Eigen::Vector2d e = (r.position_m - b.position_m).head<2>();
      const double m2 = e.dot(r.covariance_m2.topLeftCorner<2, 2>().ldlt().solve(e));
      sum += m2 / 2;  // chi-square with 2 dof, per dof
      beyond += m2 > 13.8 ? 1 : 0;  // 99.9 % quantile of chi-square(2)
      ++count;
    }
  }
  const double mean = sum / count;
  std::printf("normalised squared error per dof: %.3f over %d boards, %d beyond the bound\n", mean, count, beyond);
  EXPECT_GT(mean, 0.5);
  EXPECT_LT(mean, 1.6);
  EXPECT_LE(beyond, count / 50);
}

TEST(SelfSurvey, CollinearAnchorsAreReported) {
  std::vector<SynthBoard> b;
  for (int k = 0; k < 5; ++k) b.push_back({BoardId(101 + k), Eigen::Vector3d(2.0 * k, 0.0, 2.5), 0});
  SurveyConstraints c = HeightsConstraints(b);
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, c);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(s.status().message()).find("collinear"), std::string::npos) << s.status().message();
}

TEST(SelfSurvey, CoplanarAnchorsAreReportedIn3D) {
  auto b = InFrame(RandomBoards(6, 77, 0));
  for (auto& x : b) x.position_m.z() = 2.5;
  SurveyConstraints c;
  c.mode = SurveyMode::k3D;
  c.origin = b[0].id;
  c.plus_x = b[1].id;
  c.plus_y = b[2].id;
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, c);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(s.status().message()).find("coplanar"), std::string::npos) << s.status().message();
  // The same layout with its heights known is fine.
  Result<SelfSurvey> h = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, HeightsConstraints(b));
  EXPECT_TRUE(h.ok()) << h.status().ToString();
}

TEST(SelfSurvey, NoisyCoplanarAnchorsWithMissingPairsAreReportedIn3D) {
  // A warehouse-like ceiling grid: every anchor at 7.5 m, long pairs not heard (the MDS shape from
  // completed distances is not flat, so this exercises the chi-square test on the solution).
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    auto b = InFrame(RandomBoards(20, 300 + seed, 0, 40, 30, 7.5, 7.5, 4.0));
    SynthOptions syn;
    syn.seed = seed;
    syn.noise_min_m = 0.02;
    syn.noise_max_m = 0.06;
    syn.min_rx_dbm = -88;
    SurveyConstraints c;
    c.mode = SurveyMode::k3D;
    c.origin = b[0].id;
    c.plus_x = b[1].id;
    c.plus_y = b[2].id;
    c.heights_m = {{b[0].id, 7.5}};
    Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, syn), {}, c);
    ASSERT_FALSE(s.ok()) << "seed " << seed;
    EXPECT_EQ(s.status().code(), StatusCode::kDegenerate);
    EXPECT_NE(std::string(s.status().message()).find("coplanar"), std::string::npos) << s.status().message();
    Result<SelfSurvey> h = SolveSelfSurvey(SynthesizeRanges(b, syn), {}, HeightsConstraints(b));
    ASSERT_TRUE(h.ok()) << h.status().ToString();
  }
}

TEST(SelfSurvey, TooFewBoardsAndDisconnectedGraphsAreReported) {
  auto b = InFrame(RandomBoards(3, 5));
  std::vector<RangeSample> only_two;
  for (const RangeSample& r : SynthesizeRanges(b, ExactSynth(1))) {
    if (r.a != 103 && r.b != 103) only_two.push_back(r);
  }
  SurveyConstraints two = HeightsConstraints(b);
  two.plus_y.reset();
  two.heights_m.pop_back();
  Result<SelfSurvey> s = SolveSelfSurvey(only_two, {101, 102}, two);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDegenerate);

  auto a = InFrame(RandomBoards(4, 6));
  auto c = RandomBoards(3, 7);
  for (auto& x : c) x.id += 50;
  auto ranges = SynthesizeRanges(a, ExactSynth(1));
  const auto rc = SynthesizeRanges(c, ExactSynth(2));
  ranges.insert(ranges.end(), rc.begin(), rc.end());
  std::vector<SynthBoard> all = a;
  all.insert(all.end(), c.begin(), c.end());
  Result<SelfSurvey> d = SolveSelfSurvey(ranges, {}, HeightsConstraints(all));
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(d.status().message()).find("disconnected"), std::string::npos);
  EXPECT_NE(std::string(d.status().message()).find(BoardName(c[0].id)), std::string::npos);
}

TEST(SelfSurvey, BoardWithTooFewPairsIsNamed) {
  const auto b = InFrame(RandomBoards(6, 14));
  std::vector<RangeSample> ranges;
  for (const RangeSample& r : SynthesizeRanges(b, ExactSynth(1))) {
    const bool to106 = r.a == 106 || r.b == 106;
    if (!to106 || r.a == 101 || r.b == 101) ranges.push_back(r);  // 106 heard only 101: a circle of places
  }
  Result<SelfSurvey> s = SolveSelfSurvey(ranges, {}, HeightsConstraints(b));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(std::string(s.status().message()).find(BoardName(106)), std::string::npos) << s.status().message();
}

TEST(SelfSurvey, MirrorMustBeFixed) {
  const auto b = InFrame(RandomBoards(5, 8));
  SurveyConstraints c = HeightsConstraints(b);
  c.plus_y.reset();
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.status().message()).find("mirror"), std::string::npos);
}

TEST(SelfSurvey, MissingHeightAndUnknownConstraintBoardAreNamed) {
  const auto b = InFrame(RandomBoards(5, 9));
  SurveyConstraints c = HeightsConstraints(b);
  c.heights_m.pop_back();
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, c);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.status().message()).find(BoardName(b.back().id)), std::string::npos);

  SurveyConstraints u = HeightsConstraints(b);
  u.plus_y = 4242;
  Result<SelfSurvey> t = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, u);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(std::string(t.status().message()).find(BoardName(4242)), std::string::npos);
}

TEST(SelfSurvey, BadInputIsRejectedNamedAndTheRestSolved) {
  const auto b = InFrame(RandomBoards(8, 10));
  SynthOptions syn;
  syn.seed = 3;
  syn.rounds = 20;
  syn.nlos_pairs = {{104, 107}};
  syn.nlos_bias_m = 0.8;
  auto ranges = SynthesizeRanges(b, syn);
  ranges.push_back({101, 105, std::numeric_limits<double>::quiet_NaN(), -80, 1});
  ranges.push_back({102, 106, -0.5, -80, 1});
  std::vector<BoardId> ids;
  for (const SynthBoard& x : b) ids.push_back(x.id);
  ids.push_back(555);  // never answers
  SurveyConstraints c = HeightsConstraints(b);
  Result<SelfSurvey> s = SolveSelfSurvey(ranges, ids, c);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FALSE(s->complete);
  EXPECT_EQ(s->rejected_samples.size(), 2u);
  EXPECT_TRUE(Find(*s, 555).flags & kFlagNoData);
  EXPECT_FALSE(Find(*s, 555).estimated);
  EXPECT_TRUE(Find(*s, 104).flags & kFlagRejectedPairs);
  EXPECT_TRUE(Find(*s, 107).flags & kFlagRejectedPairs);
  bool nlos_named = false, dead_named = false;
  for (const std::string& p : s->problems) {
    nlos_named = nlos_named || (p.find(BoardName(104)) != std::string::npos && p.find(BoardName(107)) != std::string::npos);
    dead_named = dead_named || p.find(BoardName(555)) != std::string::npos;
  }
  EXPECT_TRUE(nlos_named);
  EXPECT_TRUE(dead_named);
  for (const SynthBoard& x : b) EXPECT_LT((Find(*s, x.id).position_m - x.position_m).norm(), 0.05) << BoardName(x.id);
}

TEST(SelfSurvey, UsesTheGivenDelayErrors) {
  auto b = InFrame(RandomBoards(6, 12));
  for (size_t k = 0; k < b.size(); ++k) b[k].delay_error_ticks = 10.0 * double(k) - 20.0;
  std::vector<std::pair<BoardId, double>> delays;
  for (const SynthBoard& x : b) delays.push_back({x.id, x.delay_error_ticks});
  Result<SelfSurvey> s = SolveSelfSurvey(SynthesizeRanges(b, ExactSynth(1)), {}, HeightsConstraints(b), delays);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  for (const SynthBoard& x : b) EXPECT_LT((Find(*s, x.id).position_m - x.position_m).norm(), 1e-5);
}

}  // namespace
}  // namespace uwb::calibration
