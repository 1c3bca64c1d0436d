// TagTracker's state machine (tracker_mode.h): every transition of the table, one test each, plus
// the behaviours the states stand for (an under-determined stretch holds the position while its
// covariance grows along the unobserved direction; site bounds reject the two-anchor mirror; a
// long-biased anchor is down-weighted). Noise-free or lightly noisy synthetic ranges, fixed times.
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "core/estimation/synthetic_scenario_testutil.h"
#include "core/estimation/tag_tracker.h"

namespace uwb {
namespace {

using testing::FillTable;
using testing::PaperAnchors;

constexpr int64_t kMs = 1000000;

// A 10 m x 8 m room with four anchors at 2.5 m in the corners (2-D tests run at z = 1 m).
std::vector<Eigen::Vector3d> CornerAnchors() {
  return {{0.5, 0.5, 2.5}, {9.5, 0.5, 2.5}, {9.5, 7.5, 2.5}, {0.5, 7.5, 2.5}};
}

FilterSettings TwoD() {
  FilterSettings fs;
  fs.mode = FilterMode::kFixedHeight;
  fs.fixed_height_m = 1;
  return fs;
}

class TrackerStateTest : public ::testing::Test {
 protected:
  void SetUp() override { FillTable(CornerAnchors(), &table_); }
  Scalar Range(const Vector3& p, uint16_t i) const { return (p - table_.at(i).position).norm(); }
  RangeObservation Obs(int64_t t_ns, uint16_t i, Scalar r) const {
    RangeObservation o;
    o.t_ns = t_ns;
    o.anchor_index = i;
    o.range_m = r;
    return o;
  }
  // Rounds every 100 ms from t0 to t1 (ns) to the anchors in `mask` (bit i: anchor i), one range
  // every 10 ms within a round, with Gaussian noise of `sigma` metres.
  int64_t Rounds(TagTracker* tr, const Vector3& p, int64_t t0, int64_t t1, uint32_t mask, double sigma = 0.02) {
    int64_t t = t0;
    for (; t < t1; t += 100 * kMs) {
      int k = 0;
      for (uint16_t i = 0; i < table_.size(); ++i) {
        if (!(mask & (1u << i))) continue;
        std::normal_distribution<double> n(0, sigma);
        tr->Update(Obs(t + (k++) * 10 * kMs, i, Range(p, i) + Scalar(n(rng_))));
      }
    }
    return t;
  }
  // `t` happened (it was the last one unless `last` is false) and the tracker is in `mode`.
  void ExpectTransition(const TagTracker& tr, TrackerTransition t, TrackerMode mode, bool last = true) {
    if (last) {
      EXPECT_EQ(tr.last_transition(), t) << TrackerTransitionName(tr.last_transition());
    }
    EXPECT_EQ(tr.mode(), mode) << TrackerModeName(tr.mode());
    EXPECT_GE(tr.counters().transitions[static_cast<size_t>(t)], 1u);
    EXPECT_TRUE(tr.status().ok()) << tr.status().message();  // no transition outside the table
  }
  AnchorTable table_;
  std::mt19937 rng_{7};
  const Vector3 p_{4, 3, 1};
};

TEST(TrackerModeTable, NamesAndTable) {
  std::set<std::string> names;
  for (size_t i = 0; i < kTrackerTransitions; ++i) names.insert(TrackerTransitionName(TrackerTransition(i)));
  EXPECT_EQ(names.size(), kTrackerTransitions);
  EXPECT_EQ(names.count("unknown"), 0u);
  for (size_t i = 0; i < kTrackerModes; ++i) EXPECT_STRNE(TrackerModeName(TrackerMode(i)), "unknown");
  // Every transition but kReset appears in the table; kReset goes to acquiring from anywhere.
  for (size_t i = 0; i + 1 < kTrackerTransitions; ++i) {
    bool listed = false;
    for (const TrackerTransitionRule& r : kTrackerTransitionTable) listed |= r.transition == TrackerTransition(i);
    EXPECT_TRUE(listed) << TrackerTransitionName(TrackerTransition(i));
  }
  EXPECT_TRUE(TransitionAllowed(TrackerMode::kLost, TrackerTransition::kReset, TrackerMode::kAcquiring));
  EXPECT_FALSE(TransitionAllowed(TrackerMode::kAcquiring, TrackerTransition::kAnchorsLost, TrackerMode::kTracking));
}

TEST_F(TrackerStateTest, AcquiredFromMultilateration) {
  TagTracker tr(&table_, TwoD());
  EXPECT_EQ(tr.mode(), TrackerMode::kAcquiring);
  EXPECT_EQ(tr.last_transition(), TrackerTransition::kReset);
  Rounds(&tr, p_, 0, 100 * kMs, 0b1111);
  ExpectTransition(tr, TrackerTransition::kAcquired, TrackerMode::kTracking);
  EXPECT_TRUE(tr.has_fix());
  EXPECT_LT((tr.state().position - p_).norm(), 0.1);
}

TEST_F(TrackerStateTest, AcquiredByBoundsRejectsTheMirror) {
  // Two anchors on the room's south wall: the circles meet at p_ and at its mirror across y = 0.5,
  // (4, -2), outside the room.
  TagTracker no_bounds(&table_, TwoD());
  Rounds(&no_bounds, p_, 0, 2000 * kMs, 0b0011);
  EXPECT_EQ(no_bounds.mode(), TrackerMode::kAcquiring);  // two anchors are not enough without bounds
  TagTracker tr(&table_, TwoD());
  ASSERT_TRUE(tr.SetBounds(SiteBounds::Box(0, 0, 10, 8)).ok());
  Rounds(&tr, p_, 0, 100 * kMs, 0b0011);
  ExpectTransition(tr, TrackerTransition::kAcquiredByBounds, TrackerMode::kTracking);
  EXPECT_LT((tr.state().position - p_).norm(), 0.15);
  // A fix whose mirror is inside the room too stays ambiguous: no fix.
  TagTracker ambiguous(&table_, TwoD());
  ASSERT_TRUE(ambiguous.SetBounds(SiteBounds::Box(0, 0, 10, 8)).ok());
  Rounds(&ambiguous, Vector3(4, 6, 1), 0, 2000 * kMs, 0b0101);  // diagonal pair: mirror (6.7, 2.5)
  EXPECT_EQ(ambiguous.mode(), TrackerMode::kAcquiring);
}

TEST_F(TrackerStateTest, BoundsRejectAFixOutside) {
  TagTracker tr(&table_, TwoD());
  ASSERT_TRUE(tr.SetBounds(SiteBounds::Box(0, 0, 3, 3)).ok());  // p_ = (4, 3) lies 1 m outside
  Rounds(&tr, p_, 0, 1000 * kMs, 0b1111);
  EXPECT_FALSE(tr.has_fix());
  SiteBounds bad;
  bad.vertex_count = 2;
  EXPECT_EQ(tr.SetBounds(bad).code(), StatusCode::kInvalidArgument);
}

TEST_F(TrackerStateTest, AnchorsLostAndBack) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 3000 * kMs, 0b1111);
  ASSERT_EQ(tr.mode(), TrackerMode::kTracking);
  t = Rounds(&tr, p_, t, t + 3000 * kMs, 0b0001);  // one anchor: x y not observable
  ExpectTransition(tr, TrackerTransition::kAnchorsLost, TrackerMode::kUnderDetermined);
  EXPECT_TRUE(tr.state().flags & kTrackUnderDetermined);
  Rounds(&tr, p_, t, t + 200 * kMs, 0b0011);
  ExpectTransition(tr, TrackerTransition::kAnchorsBack, TrackerMode::kTracking);
}

TEST_F(TrackerStateTest, SilenceResumedTimedOutResumedFromPrior) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 3000 * kMs, 0b1111);
  tr.AdvanceTo(t + 1000 * kMs);  // > coast_flag_s without a range
  ExpectTransition(tr, TrackerTransition::kSilence, TrackerMode::kCoasting);
  EXPECT_TRUE(tr.has_fix());
  EXPECT_TRUE(tr.state().flags & kTrackCoasting);
  t = Rounds(&tr, p_, t + 1000 * kMs, t + 1100 * kMs, 0b1111);
  // The first range resumes (under-determined: one anchor heard), the second completes the geometry.
  ExpectTransition(tr, TrackerTransition::kResumed, TrackerMode::kTracking, /*last=*/false);
  // Silence past track_timeout_s: lost, no fix reported, the prior held.
  tr.AdvanceTo(t + 5000 * kMs);
  ExpectTransition(tr, TrackerTransition::kTimedOut, TrackerMode::kLost);
  EXPECT_FALSE(tr.has_fix());
  EXPECT_FALSE(tr.state().flags & kTrackHasFix);
  // One anchor comes back (no fix possible): after init_window_s the prior resumes, under-determined.
  Rounds(&tr, p_, t + 5000 * kMs, t + 6000 * kMs, 0b0001);
  ExpectTransition(tr, TrackerTransition::kResumedFromPrior, TrackerMode::kUnderDetermined);
  EXPECT_TRUE(tr.has_fix());
  EXPECT_LT((tr.state().position - p_).norm(), 0.3);  // the tag did not move: held
}

TEST_F(TrackerStateTest, ReacquiredFromLost) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 3000 * kMs, 0b1111);
  tr.AdvanceTo(t + 5000 * kMs);
  ASSERT_EQ(tr.mode(), TrackerMode::kLost);
  const Vector3 moved(7, 5, 1);  // the tag walked while nothing was heard
  Rounds(&tr, moved, t + 5000 * kMs, t + 5100 * kMs, 0b1111);
  ExpectTransition(tr, TrackerTransition::kReacquiredFromLost, TrackerMode::kTracking);
  EXPECT_LT((tr.state().position - moved).norm(), 0.15);
}

TEST_F(TrackerStateTest, PriorForgotten) {
  FilterSettings fs = TwoD();
  fs.lost_max_sigma_m = 1;
  TagTracker tr(&table_, fs);
  const int64_t t = Rounds(&tr, p_, 0, 3000 * kMs, 0b1111);
  tr.AdvanceTo(t + 5000 * kMs);
  ASSERT_EQ(tr.mode(), TrackerMode::kLost);
  tr.AdvanceTo(t + 60000 * kMs);  // still: the prior only diffuses, lost_diffusion_m2ps * 55 s > 1 m^2
  ExpectTransition(tr, TrackerTransition::kPriorForgotten, TrackerMode::kAcquiring);
}

TEST_F(TrackerStateTest, ReacquiredWhenUncertain) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 1000 * kMs, 0b1111);  // moving on arrival: not yet still
  ASSERT_FALSE(tr.still());
  t = Rounds(&tr, p_, t, t + 6000 * kMs, 0b0001);  // under-determined: the doubt grows
  ASSERT_EQ(tr.mode(), TrackerMode::kUnderDetermined);
  ASSERT_GT(std::sqrt(tr.state().position_covariance.trace()), tr.settings().reacquire_sigma_m);
  Rounds(&tr, p_, t, t + 100 * kMs, 0b1111);
  ExpectTransition(tr, TrackerTransition::kReacquired, TrackerMode::kTracking);
  EXPECT_LT(std::sqrt(tr.state().position_covariance.trace()), 0.5);
}

TEST_F(TrackerStateTest, GateRecoveryAfterAJump) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 3000 * kMs, 0b1111);
  const Vector3 far(8, 6, 1);  // the tag "teleports": every range is rejected
  bool recovered = false;
  for (int64_t end = t + 3000 * kMs; t < end && !recovered; t += 100 * kMs) {
    Rounds(&tr, far, t, t + 100 * kMs, 0b1111);
    recovered = tr.counters().transitions[static_cast<size_t>(TrackerTransition::kGateRecovery)] > 0;
  }
  ASSERT_TRUE(recovered);
  Rounds(&tr, far, t, t + 500 * kMs, 0b1111);
  EXPECT_LT((tr.state().position - far).norm(), 0.15);
}

TEST_F(TrackerStateTest, Reset) {
  TagTracker tr(&table_, TwoD());
  Rounds(&tr, p_, 0, 1000 * kMs, 0b1111);
  tr.Reset();
  EXPECT_EQ(tr.last_transition(), TrackerTransition::kReset);
  EXPECT_EQ(tr.mode(), TrackerMode::kAcquiring);
  EXPECT_FALSE(tr.has_fix());
}

// An under-determined stretch holds a still tag's position, and the covariance grows along the
// direction the one heard anchor does not observe (the tangent of its range circle), not along the
// range.
TEST_F(TrackerStateTest, UnderDeterminedHoldsAndGrowsAlongTheUnobservedDirection) {
  TagTracker tr(&table_, TwoD());
  int64_t t = Rounds(&tr, p_, 0, 5000 * kMs, 0b1111);
  ASSERT_TRUE(tr.still());
  const Vector3 anchor = table_.at(0).position;
  Vector2 radial = (p_ - anchor).head<2>().normalized();
  const Vector2 tangent(-radial.y(), radial.x());
  double last_tangent_var = 0;
  for (int k = 0; k < 4; ++k) {
    t = Rounds(&tr, p_, t, t + 5000 * kMs, 0b0001);
    const TrackState s = tr.state();
    ASSERT_EQ(tr.mode(), TrackerMode::kUnderDetermined);
    const Matrix2 P = s.position_covariance.topLeftCorner<2, 2>();
    const double tangent_var = tangent.dot(P * tangent);
    const double radial_var = radial.dot(P * radial);
    EXPECT_LT((s.position - p_).head<2>().norm(), 0.1) << "after " << (k + 1) * 5 << " s";
    EXPECT_GT(tangent_var, 4 * radial_var);
    EXPECT_GT(tangent_var, last_tangent_var);
    last_tangent_var = tangent_var;
  }
}

// A walking tag heard by one anchor: the estimate does not walk along the range circle (the old
// failure: 2-3.5 m along it), and the truth stays inside the 3-sigma ellipse.
TEST_F(TrackerStateTest, UnderDeterminedDoesNotSlideAlongTheCircle) {
  TagTracker tr(&table_, TwoD());
  int64_t t = 0;
  Vector3 p(2, 2, 1);
  for (; t < 4000 * kMs; t += 100 * kMs) {  // walk east at 1 m/s, all anchors
    p.x() = 2 + Scalar(t) * Scalar(1e-9);
    Rounds(&tr, p, t, t + 100 * kMs, 0b1111);
  }
  for (; t < 9000 * kMs; t += 100 * kMs) Rounds(&tr, p, t, t + 100 * kMs, 0b0001);  // stops; one anchor
  const TrackState s = tr.state();
  EXPECT_LT((s.position - p).head<2>().norm(), 1.0);
  const Vector2 e = (s.position - p).head<2>();
  const Matrix2 P = s.position_covariance.topLeftCorner<2, 2>();
  EXPECT_LT(e.dot(P.inverse() * e), 9.0 * 2);
}

// One anchor reads 0.6 m long (NLOS, no diagnostics): its ranges are down-weighted or rejected and
// the estimate stays close, much closer than the plain least-squares fix over the same ranges.
TEST_F(TrackerStateTest, LongBiasedAnchorIsDownWeighted) {
  TagTracker tr(&table_, TwoD());
  int64_t t = 0;
  size_t biased = 0, biased_full_weight = 0;
  for (; t < 20000 * kMs; t += 100 * kMs) {
    for (uint16_t i = 0; i < table_.size(); ++i) {
      std::normal_distribution<double> n(0, 0.03);
      const Scalar r = Range(p_, i) + Scalar(n(rng_)) + (i == 2 ? Scalar(0.6) : Scalar(0));
      const MeasurementStatus st = tr.Update(Obs(t + i * 10 * kMs, i, r));
      if (i == 2 && t > 2000 * kMs) {
        ++biased;
        biased_full_weight += st.result == MeasurementResult::kFused && st.weight == 1;
      }
    }
  }
  EXPECT_LT(double(biased_full_weight), 0.2 * double(biased));
  // Least squares over one exact round with the biased anchor is about 0.35 m off here.
  EXPECT_LT((tr.state().position - p_).head<2>().norm(), 0.15);
}

}  // namespace
}  // namespace uwb
