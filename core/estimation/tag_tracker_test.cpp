// TagTracker: per-measurement behaviour (status records, acquisition, gating bookkeeping, reset).
#include "core/estimation/tag_tracker.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"

namespace uwb {
namespace {

using testing::FillTable;
using testing::PaperAnchors;

constexpr int64_t kMs = 1000000;

class TagTrackerTest : public ::testing::Test {
 protected:
  void SetUp() override { FillTable(PaperAnchors(), &table_); }
  // Exact range from `p` to anchor i.
  Scalar Range(const Vector3& p, uint16_t i) const { return (p - table_.at(i).position).norm(); }
  RangeObservation Obs(int64_t t_ns, uint16_t i, Scalar r, Scalar diag = Scalar(2)) const {
    RangeObservation o;
    o.t_ns = t_ns;
    o.anchor_index = i;
    o.range_m = r;
    o.rx_minus_fp_db = diag;
    return o;
  }
  // One noise-free round to every anchor, 20 ms apart, starting at t0.
  void Round(TagTracker* tr, const Vector3& p, int64_t t0) const {
    for (uint16_t i = 0; i < table_.size(); ++i) tr->Update(Obs(t0 + i * 20 * kMs, i, Range(p, i)));
  }
  AnchorTable table_;
};

TEST_F(TagTrackerTest, UnknownStaleImplausible) {
  TagTracker tr(&table_, FilterSettings{});
  EXPECT_EQ(tr.Update(Obs(0, 9, 3)).result, MeasurementResult::kUnknownAnchor);
  EXPECT_EQ(tr.Update(Obs(1000 * kMs, 0, 3)).result, MeasurementResult::kBuffered);
  EXPECT_EQ(tr.Update(Obs(500 * kMs, 1, 3)).result, MeasurementResult::kRejectedStale);
  EXPECT_EQ(tr.Update(Obs(1000 * kMs, 1, std::numeric_limits<Scalar>::quiet_NaN())).result,
            MeasurementResult::kRejectedImplausible);
  EXPECT_EQ(tr.Update(Obs(1000 * kMs, 1, -1)).result, MeasurementResult::kRejectedImplausible);
  EXPECT_EQ(tr.Update(Obs(1000 * kMs, 1, 500)).result, MeasurementResult::kRejectedImplausible);
  EXPECT_EQ(tr.Update(Obs(1000 * kMs, 1, Scalar(-0.2))).result, MeasurementResult::kBuffered);
  const TrackerCounters& c = tr.counters();
  EXPECT_EQ(c.unknown_anchor, 1u);
  EXPECT_EQ(c.rejected_stale, 1u);
  EXPECT_EQ(c.rejected_implausible, 3u);
  EXPECT_EQ(c.buffered, 2u);
  EXPECT_FALSE(tr.has_fix());
  EXPECT_STREQ(MeasurementResultName(MeasurementResult::kRejectedGate), "rejected_gate");
  EXPECT_STREQ(MeasurementResultName(MeasurementResult::kUnknownAnchor), "unknown_anchor");
}

TEST_F(TagTrackerTest, AcquiresIn3DAfterFourAnchors) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, Scalar(1.2));
  // Anchors 0-3 are nearly coplanar (2.6-3.0 m high); the low anchor 4 makes z solvable.
  const uint16_t order[] = {4, 0, 1, 2};
  for (uint16_t k = 0; k < 3; ++k) tr.Update(Obs(k * 20 * kMs, order[k], Range(p, order[k])));
  EXPECT_FALSE(tr.has_fix());
  tr.Update(Obs(60 * kMs, 2, Range(p, 2)));
  ASSERT_TRUE(tr.has_fix());
  EXPECT_EQ(tr.counters().acquisitions, 1u);
  const TrackState s = tr.state();
  EXPECT_EQ(s.t_ns, 60 * kMs);
  EXPECT_LT((s.position - p).norm(), 0.01);
  EXPECT_TRUE(s.flags & kTrackHasFix);
  EXPECT_FALSE(s.flags & kTrackFixedHeight);
  EXPECT_FALSE(s.flags & kTrackReacquired);
  EXPECT_GT(s.position_covariance.trace(), 0);
}

TEST_F(TagTrackerTest, AcquiresInFixedHeightAfterThreeAnchors) {
  FilterSettings fs;
  fs.mode = FilterMode::kFixedHeight;
  fs.fixed_height_m = Scalar(1.0);
  TagTracker tr(&table_, fs);
  const Vector3 p(3, 5, 1);
  for (uint16_t i = 0; i < 3; ++i) tr.Update(Obs(i * 20 * kMs, i, Range(p, i)));
  ASSERT_TRUE(tr.has_fix());
  const TrackState s = tr.state();
  EXPECT_LT((s.position - p).norm(), 0.01);
  EXPECT_EQ(s.position.z(), Scalar(1.0));
  EXPECT_TRUE(s.flags & kTrackFixedHeight);
  EXPECT_EQ(s.position_covariance(2, 2), 0);
}

// Status record of one update checked against a hand computation from the public prior state.
TEST_F(TagTrackerTest, StatusRecordMatchesHandComputation) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, 0);
  Round(&tr, p, 0);
  ASSERT_TRUE(tr.has_fix());
  const TrackState prior = tr.state();
  const int64_t t = prior.t_ns;  // same time: no prediction
  const uint16_t a = 0;
  const Scalar measured = Range(p, a) + Scalar(0.05);
  const MeasurementStatus st = tr.Update(Obs(t, a, measured));
  const Vector3 d = prior.position - table_.at(a).position;
  const Scalar predicted = d.norm();
  const Vector3 h = d / predicted;
  const Scalar S = h.dot(prior.position_covariance * h) + Scalar(0.01);  // R = 0.1^2
  EXPECT_EQ(st.result, MeasurementResult::kFused);
  EXPECT_NEAR(st.observation_m, measured, 1e-6);
  EXPECT_NEAR(st.predicted_m, predicted, 1e-6);
  EXPECT_NEAR(st.innovation_m, measured - predicted, 1e-6);
  EXPECT_NEAR(st.measurement_sigma_m, 0.1, 1e-7);
  EXPECT_NEAR(st.innovation_variance_m2, S, 1e-6);
  EXPECT_NEAR(st.test_ratio, (measured - predicted) * (measured - predicted) / (3.5 * 3.5 * S), 1e-6);
  // The posterior moved along h by K * innovation with K_pos = P h / S.
  const Vector3 expected = prior.position + prior.position_covariance * h * (st.innovation_m / S);
  EXPECT_LT((tr.state().position - expected).norm(), 1e-6);
}

TEST_F(TagTrackerTest, AnchorBiasSubtractedWhenEnabled) {
  AnchorTable t;
  ASSERT_TRUE(t.Add(1, Vector3(0, 0, 3), Scalar(0.3)).ok());
  FilterSettings fs;
  TagTracker on(&t, fs);
  EXPECT_NEAR(on.Update(Obs(0, 0, Scalar(5.3))).observation_m, 5.0, 1e-6);
  fs.use_anchor_bias = false;
  TagTracker off(&t, fs);
  EXPECT_NEAR(off.Update(Obs(0, 0, Scalar(5.3))).observation_m, 5.3, 1e-6);
}

TEST_F(TagTrackerTest, NlosDiagnosticsInflateOrReject) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, 0);
  Round(&tr, p, 0);
  ASSERT_TRUE(tr.has_fix());
  const MeasurementStatus rej = tr.Update(Obs(200 * kMs, 1, Range(p, 1) + 1, Scalar(15)));
  EXPECT_EQ(rej.result, MeasurementResult::kRejectedNlos);
  EXPECT_TRUE(rej.nlos_suspected);
  const MeasurementStatus inf = tr.Update(Obs(220 * kMs, 2, Range(p, 2), Scalar(9)));
  EXPECT_EQ(inf.result, MeasurementResult::kFused);
  EXPECT_TRUE(inf.nlos_suspected);
  EXPECT_NEAR(inf.measurement_sigma_m, 0.25, 1e-6);
  const MeasurementStatus los = tr.Update(Obs(240 * kMs, 3, Range(p, 3), Scalar(3)));
  EXPECT_FALSE(los.nlos_suspected);
  EXPECT_NEAR(los.measurement_sigma_m, 0.1, 1e-6);
  EXPECT_EQ(tr.counters().rejected_nlos, 1u);
}

TEST_F(TagTrackerTest, ResetDropsFixAndReacquires) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, 0);
  Round(&tr, p, 0);
  ASSERT_TRUE(tr.has_fix());
  tr.Reset();
  EXPECT_FALSE(tr.has_fix());
  EXPECT_EQ(tr.counters().acquisitions, 0u);
  EXPECT_EQ(tr.counters().fused, 0u);
  // Time restarts after Reset: an earlier timestamp is accepted again.
  EXPECT_EQ(tr.Update(Obs(10 * kMs, 0, Range(p, 0))).result, MeasurementResult::kBuffered);
  Round(&tr, p, 20 * kMs);
  ASSERT_TRUE(tr.has_fix());
  EXPECT_TRUE(tr.state().flags & kTrackReacquired);
  EXPECT_EQ(tr.counters().acquisitions, 1u);
  Round(&tr, p, 200 * kMs);
  EXPECT_FALSE(tr.state().flags & kTrackReacquired);
}

TEST_F(TagTrackerTest, InvalidSettingsKeepTheOldOnes) {
  FilterSettings fs;
  fs.range_sigma_m = Scalar(0.05);
  TagTracker tr(&table_, fs);
  Round(&tr, Vector3(4, 4, 0), 0);
  ASSERT_TRUE(tr.has_fix());
  FilterSettings bad = fs;
  bad.gate_sigma = -1;
  bad.range_sigma_m = Scalar(0.2);
  const Status s = tr.Configure(bad);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tr.settings().range_sigma_m, Scalar(0.05));
  EXPECT_EQ(tr.settings().gate_sigma, fs.gate_sigma);
  EXPECT_TRUE(tr.has_fix());
  FilterSettings good = fs;
  good.accel_noise_mps2 = 2;
  EXPECT_TRUE(tr.Configure(good).ok());
  EXPECT_EQ(tr.settings().accel_noise_mps2, 2);
  EXPECT_TRUE(tr.has_fix());  // track kept
  good.mode = FilterMode::kFixedHeight;
  EXPECT_TRUE(tr.Configure(good).ok());
  EXPECT_FALSE(tr.has_fix());  // geometry changed: re-acquire
}

TEST_F(TagTrackerTest, ConstructorWithInvalidSettingsUsesDefaults) {
  FilterSettings bad;
  bad.range_sigma_m = 0;
  TagTracker tr(&table_, bad);
  EXPECT_EQ(tr.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tr.settings().range_sigma_m, FilterSettings{}.range_sigma_m);
}

TEST_F(TagTrackerTest, PredictToExtrapolatesWithoutChangingTheTracker) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, 0);
  Round(&tr, p, 0);
  Round(&tr, p, 100 * kMs);
  const TrackState now = tr.state();
  const TrackState later = tr.PredictTo(now.t_ns + 2000 * kMs);
  EXPECT_EQ(later.t_ns, now.t_ns + 2000 * kMs);
  EXPECT_GT(later.position_covariance.trace(), now.position_covariance.trace());
  EXPECT_TRUE(later.flags & kTrackCoasting);
  EXPECT_FALSE(now.flags & kTrackCoasting);
  EXPECT_EQ(tr.state().position, now.position);
  EXPECT_EQ(tr.PredictTo(0).t_ns, now.t_ns);  // never backwards
}

TEST_F(TagTrackerTest, UpdateBatchReportsEveryMeasurement) {
  TagTracker tr(&table_, FilterSettings{});
  const Vector3 p(4, 4, 0);
  RangeObservation obs[10];
  for (uint16_t k = 0; k < 10; ++k) obs[k] = Obs(k * 20 * kMs, k % 5, Range(p, k % 5));
  MeasurementStatus st[10];
  const size_t fused = tr.UpdateBatch(obs, 10, st);
  // Anchors 0-3 alone are too close to coplanar for a 3D fix: the 5th range (anchor 4) acquires.
  EXPECT_EQ(fused, 5u);
  EXPECT_EQ(st[4].result, MeasurementResult::kBuffered);
  EXPECT_EQ(st[9].result, MeasurementResult::kFused);
  EXPECT_EQ(tr.UpdateBatch(obs, 0, nullptr), 0u);
}

TEST_F(TagTrackerTest, TagOnAnAnchorGivesNoNaN) {
  // Tag sitting on anchor 4 (the low one): its ranges are ~0, and the estimate crosses the anchor.
  const Vector3 p = table_.at(4).position;
  TagTracker tr(&table_, FilterSettings{});
  for (int r = 0; r < 50; ++r) {
    for (uint16_t i = 0; i < 5; ++i) {
      const MeasurementStatus st = tr.Update(Obs((r * 5 + i) * 20 * kMs, i, Range(p, i)));
      EXPECT_TRUE(std::isfinite(st.innovation_variance_m2));
      EXPECT_TRUE(std::isfinite(st.test_ratio));
    }
  }
  ASSERT_TRUE(tr.has_fix());
  const TrackState s = tr.state();
  EXPECT_TRUE(s.position.allFinite());
  EXPECT_TRUE(s.position_covariance.allFinite());
  EXPECT_LT((s.position - p).norm(), 0.1);
  // Force the estimate exactly onto the anchor's position via a fresh fixed-height track at its height.
  FilterSettings fs;
  fs.mode = FilterMode::kFixedHeight;
  fs.fixed_height_m = p.z();
  TagTracker fh(&table_, fs);
  for (int r = 0; r < 20; ++r) {
    for (uint16_t i = 0; i < 5; ++i) fh.Update(Obs((r * 5 + i) * 20 * kMs, i, Range(p, i)));
  }
  ASSERT_TRUE(fh.has_fix());
  EXPECT_TRUE(fh.state().position.allFinite());
  EXPECT_LT((fh.state().position - p).norm(), 0.1);
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

// Two anchors at the two ends of a 2 m wide corridor, then only the west one for a minute while the
// tag stands still: the held track's doubt across the corridor grows (hold diffusion) past the
// corridor's width. The reported estimate takes the floor as a prior (floor_prior.h): its variance
// across is no more than a uniform one's over the 2 m, and it lies on the floor. In a hall as wide
// as the doubt the same track reports its own, larger variance.
TrackState HeldInCorridor(const SiteBounds& bounds, TrackerMode* mode) {
  AnchorTable table;
  testing::FillTable({Eigen::Vector3d(0.3, 0.4, 2.4), Eigen::Vector3d(29.7, 1.6, 2.4)}, &table);
  FilterSettings s;
  s.mode = FilterMode::kFixedHeight;
  s.fixed_height_m = 1;
  const Vector3 truth(8, Scalar(1.2), 1);
  TagTracker tr(&table, s);
  EXPECT_TRUE(tr.SetBounds(bounds).ok());
  for (int64_t k = 0; k < 630; ++k) {  // 10 Hz: 3 s both anchors, then 60 s the west one only
    for (uint16_t i = 0; i < (k < 30 ? 2 : 1); ++i) {
      RangeObservation o;
      o.t_ns = k * 100 * kMs + i * 20 * kMs;
      o.anchor_index = i;
      o.range_m = (truth - table.at(i).position).norm() + Scalar(0.02) * Scalar((k * 7 + i * 3) % 5 - 2) / 2;
      tr.Update(o);
    }
  }
  *mode = tr.mode();
  EXPECT_TRUE(tr.has_fix());
  return tr.state();
}

TEST(TagTrackerFloorPrior, HeldTrackInACorridorReportsNoMoreDoubtThanTheFloorAllows) {
  TrackerMode mode;
  const TrackState corridor = HeldInCorridor(SiteBounds::Box(0, 0, 30, 2), &mode);
  EXPECT_EQ(mode, TrackerMode::kUnderDetermined);
  EXPECT_LT(corridor.position_covariance(1, 1), Scalar(4.0 / 12 + 0.01));
  EXPECT_GT(corridor.position_covariance(1, 1), Scalar(0.1));
  EXPECT_GE(corridor.position.y(), 0);
  EXPECT_LE(corridor.position.y(), 2);
  const TrackState hall = HeldInCorridor(SiteBounds::Box(0, -20, 30, 22), &mode);
  EXPECT_EQ(mode, TrackerMode::kUnderDetermined);
  EXPECT_GT(hall.position_covariance(1, 1), Scalar(0.5));
  EXPECT_NEAR(hall.position.x(), corridor.position.x(), 0.2);
}

}  // namespace
}  // namespace uwb
