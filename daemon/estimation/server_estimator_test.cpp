#include "daemon/estimation/server_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "daemon/estimation/window/window_testutil.h"

namespace uwb {
namespace {

std::vector<EstimatorAnchor> PaperRoom() {
  return {{2, 102, Vector3(0.81, 3.63, 3.01), 0}, {3, 103, Vector3(0.81, 6.38, 3.01), 0},
          {4, 104, Vector3(6.31, 7.66, 2.83), 0}, {5, 105, Vector3(6.72, 3.65, 2.64), 0},
          {6, 106, Vector3(2.77, 0.07, 0.91), 0}};
}

// Feeds `seconds` of 10 Hz rounds with 3 cm range noise for a static tag at `truth`.
void Feed(ServerEstimator* est, uint64_t tag, const Vector3& truth, double seconds, int64_t* t_ns,
          PositionUpdate* u, std::mt19937* rng) {
  std::normal_distribution<double> noise(0, 0.03);
  const auto anchors = PaperRoom();
  for (int k = 0; k < int(seconds * 10); ++k) {
    std::vector<ServerRange> r;
    for (const auto& a : anchors) r.push_back({a.short_address, Scalar((a.position_m - truth).norm() + noise(*rng)), 2});
    *t_ns += 100'000'000;
    est->OnRanges(tag, *t_ns, *t_ns, r, u);
  }
}

TEST(ServerEstimator, ConvergesOnStaticTagAndReportsMeasurements) {
  ServerEstimator est;
  ASSERT_EQ(est.SetAnchors(PaperRoom()), 5u);
  std::mt19937 rng(7);
  int64_t t = 0;
  PositionUpdate u;
  const Vector3 truth(3, 4, 1);
  Feed(&est, 1, truth, 5, &t, &u, &rng);
  ASSERT_TRUE(u.server.valid);
  EXPECT_LT((u.server.position_m - truth).norm(), 0.10);
  EXPECT_EQ(u.tag_device_id, 1u);
  EXPECT_EQ(u.measurement_count, 5);
  EXPECT_EQ(u.measurements[0].anchor_device_id, 102u);
  EXPECT_FALSE(u.tag.valid);
  EXPECT_EQ(u.cross_check, CrossCheckState::kNoData);
}

TEST(ServerEstimator, CrossCheckAgreesThenDivergesThenNoData) {
  ServerEstimator est;
  est.SetAnchors(PaperRoom());
  std::mt19937 rng(11);
  int64_t t = 0;
  PositionUpdate u;
  const Vector3 truth(5, 5, 1.2);
  Feed(&est, 9, truth, 4, &t, &u, &rng);
  TagReport good{t, truth + Vector3(0.02, -0.01, 0.03), Matrix3::Identity() * 0.0025};
  EXPECT_TRUE(est.OnTagReport(9, good, t, &u));
  EXPECT_EQ(u.cross_check, CrossCheckState::kAgree);
  EXPECT_TRUE(u.tag.valid);
  EXPECT_LT(u.discrepancy_m, 0.15);
  TagReport bad{t, truth + Vector3(1.5, 0, 0), Matrix3::Identity() * 0.0025};
  bool changed = false;
  for (int i = 0; i < 3; ++i) {
    Feed(&est, 9, truth, 0.1, &t, &u, &rng);
    bad.board_t_ns = t;
    changed = est.OnTagReport(9, bad, t, &u);
  }
  EXPECT_TRUE(changed);
  EXPECT_EQ(u.cross_check, CrossCheckState::kDiverged);
  EXPECT_NEAR(u.discrepancy_m, 1.5, 0.15);
  EXPECT_GT(u.discrepancy_normalised, 4.0);
  int events = 0;
  est.Tick(t + 3'000'000'000, [&](uint64_t tag, const PositionUpdate& e) {
    EXPECT_EQ(tag, 9u);
    EXPECT_EQ(e.cross_check, CrossCheckState::kNoData);
    ++events;
  });
  EXPECT_EQ(events, 1);
}

TEST(ServerEstimator, UnknownAnchorIsCountedAndIgnored) {
  ServerEstimator est;
  est.SetAnchors(PaperRoom());
  PositionUpdate u;
  std::vector<ServerRange> r{{77, 3.0f, 0}, {2, 3.0f, 0}};
  est.OnRanges(1, 1000, 1000, r, &u);
  EXPECT_EQ(est.unknown_anchor_ranges(), 1u);
  EXPECT_EQ(u.measurement_count, 1);
}

TEST(ServerEstimator, PerTagStateFitsSixteenKiB) {
  // The window estimator, the cross-check and the last report together: at most 16 KiB.
  EXPECT_LE(ServerEstimator::tag_state_bytes(), kWindowBytesLimit);
}

// The server estimate is robust without diagnostics: one anchor reading 1.5 m long (NLOS, power
// gap unknown) barely moves it.
TEST(ServerEstimator, LongBiasedAnchorWithoutDiagnosticsIsDownWeighted) {
  ServerEstimator est;
  est.SetAnchors(PaperRoom());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.03);
  const Vector3 truth(3, 4, 1);
  PositionUpdate u;
  int64_t t = 0;
  for (int k = 0; k < 80; ++k) {
    std::vector<ServerRange> r;
    for (const auto& a : PaperRoom()) {
      const double bias = a.short_address == 4 && k > 20 ? 1.5 : 0.0;
      r.push_back({a.short_address, Scalar((a.position_m - truth).norm() + bias + noise(rng)), Scalar(NAN)});
    }
    t += 100'000'000;
    est.OnRanges(5, t, t, r, &u);
  }
  ASSERT_TRUE(u.server.valid);
  EXPECT_LT((u.server.position_m - truth).norm(), 0.15);
  int rejected = 0;
  for (int i = 0; i < u.measurement_count; ++i) {
    if (u.measurements[size_t(i)].status.result == MeasurementResult::kRejectedGate) ++rejected;
  }
  EXPECT_EQ(rejected, 1);
}

// The "biased ranges at a high rate": 8 anchors at 100 Hz in LOS, each reading long by its
// own 0.1-0.3 m. The server estimate must keep (not gate away) the good ranges and be no worse than
// per-epoch least squares on the same ranges. (The EKF server estimate rejected several % of them.)
TEST(ServerEstimator, BiasedHighRateRangesKeptAndNoWorseThanLeastSquares) {
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    testing::EpochScenario sc;
    sc.seed = seed;
    sc.anchors = testing::RingAnchors(8, 10, 8, 0.4, 2.9);
    sc.truth = [](double t) {
      const double a = t / 2.5;
      return Eigen::Vector3d(5 + 2.5 * std::cos(a), 4 + 2.5 * std::sin(a), 1.1);
    };
    sc.rate_hz = 100;
    sc.duration_s = 20;
    sc.noise_sigma_m = 0.05;
    sc.bias_min_m = 0.1;
    sc.bias_max_m = 0.3;
    std::vector<EstimatorAnchor> anchors;
    AnchorTable table;
    for (size_t i = 0; i < sc.anchors.size(); ++i) {
      anchors.push_back({uint16_t(i + 1), 100 + i, sc.anchors[i].cast<Scalar>(), 0});
      ASSERT_TRUE(table.Add(uint32_t(i + 1), sc.anchors[i].cast<Scalar>()).ok());
    }
    ServerEstimator est;
    ASSERT_EQ(est.SetAnchors(anchors), 8u);
    const std::vector<testing::Epoch> epochs = testing::GenerateEpochs(sc);
    testing::ErrorAccumulator acc;
    size_t fused = 0, rejected = 0;
    PositionUpdate u;
    for (const testing::Epoch& e : epochs) {
      std::vector<ServerRange> r;
      for (const RangeObservation& o : e.ranges) r.push_back({uint16_t(o.anchor_index + 1), o.range_m, Scalar(NAN)});
      est.OnRanges(1, e.t_ns, e.t_ns, r, &u);
      if (double(e.t_ns) * 1e-9 - 1.0 < 3.0) continue;
      ASSERT_TRUE(u.server.valid);
      acc.Add((u.server.position_m.cast<double>() - e.truth).norm());
      for (int i = 0; i < u.measurement_count; ++i) {
        const MeasurementResult m = u.measurements[size_t(i)].status.result;
        if (m == MeasurementResult::kFused) ++fused;
        if (m == MeasurementResult::kRejectedGate) ++rejected;
      }
    }
    const testing::ErrorStats s = acc.Stats();
    const testing::ErrorStats ls = testing::LeastSquaresBaseline(epochs, table, FilterSettings{}, 3.0);
    const double rejected_share = double(rejected) / double(fused + rejected);
    std::printf("seed %u: server rmse %.3f (LS %.3f), gate rejected %.2f %%\n", seed, s.rmse_m, ls.rmse_m,
                100 * rejected_share);
    EXPECT_LE(s.rmse_m, ls.rmse_m) << "seed " << seed;
    EXPECT_LT(rejected_share, 0.01) << "seed " << seed;
  }
}

TEST(ServerEstimator, BoundsAreValidatedAndRefuseAFixOutside) {
  ServerEstimator est;
  est.SetAnchors(PaperRoom());
  SiteBounds broken;
  broken.vertex_count = 2;
  EXPECT_FALSE(est.SetBounds(broken).ok());
  // A box that leaves the tag's true position (3, 4) outside: no fix is accepted.
  ASSERT_TRUE(est.SetBounds(SiteBounds::Box(5, 5, 9, 9)).ok());
  std::mt19937 rng(5);
  int64_t t = 0;
  PositionUpdate u;
  Feed(&est, 2, Vector3(3, 4, 1), 2, &t, &u, &rng);
  EXPECT_FALSE(u.server.valid);
  // Without bounds the same ranges give a fix.
  ASSERT_TRUE(est.SetBounds(SiteBounds{}).ok());
  Feed(&est, 3, Vector3(3, 4, 1), 2, &t, &u, &rng);
  EXPECT_TRUE(u.server.valid);
}

}  // namespace
}  // namespace uwb
