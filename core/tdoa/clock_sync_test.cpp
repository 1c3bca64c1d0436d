// Built twice: against uwb_core (Scalar = double) and uwb_core_mcu (Scalar = float). The clocks here
// are an independent model (long double ticks of true time), not the code under test.
#include "core/tdoa/clock_sync.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "core/time/device_time.h"

namespace uwb {
namespace {

constexpr bool kFloat = sizeof(Scalar) == 4;

// A DW3000 counter: ticks(t) = start + F * (t + ppm * 1e-6 * t + drift * 1e-6 * t^2 / 2), t seconds.
struct TestClock {
  long double start = 0;
  long double ppm = 0;
  long double drift_ppm_per_s = 0;
  long double Ticks(long double t) const {
    return start + static_cast<long double>(kDeviceTicksPerSecond) *
                       (t + ppm * 1e-6L * t + drift_ppm_per_s * 1e-6L * t * t / 2);
  }
  uint64_t Stamp(long double t, long double noise_ticks = 0) const {
    return WrapDeviceTime(static_cast<uint64_t>(std::floor(Ticks(t) + noise_ticks)));
  }
};

constexpr double kDistanceM = 31.7;
const long double kTofS = kDistanceM / 299792458.0L;

struct Rig {
  TestClock reference;
  TestClock anchor;
  double noise_ticks = 0;
  std::mt19937_64 rng{1};
  ClockSync sync;

  // Reference sends at true time t (its TX stamp exact: the counter floor), anchor receives at t + tof.
  Status SyncAt(long double t) {
    std::normal_distribution<double> n(0, 1);
    SyncObservation s;
    s.reference_tx_ticks = reference.Stamp(t);
    // The TX really starts at the floored tick: the true send time of that stamp.
    const long double t_tx = t - (reference.Ticks(t) - std::floor(reference.Ticks(t))) /
                                     static_cast<long double>(kDeviceTicksPerSecond);
    s.local_rx_ticks = anchor.Stamp(t_tx + kTofS, noise_ticks * n(rng));
    return sync.AddSync(s);
  }
  // Error of converting the anchor's stamp of an event at true time t, ticks (converted - truth).
  Result<double> ErrorAt(long double t, double* sigma = nullptr, bool* interpolated = nullptr) {
    const uint64_t local = anchor.Stamp(t);
    const long double true_local = anchor.Ticks(t);
    const Result<ReferenceTime> r = sync.ToReference(local);
    if (!r.ok()) return r.status();
    if (sigma) *sigma = r->sigma_ticks;
    if (interpolated) *interpolated = r->interpolated;
    // Truth: reference counter at the instant the anchor counter read `local`.
    const long double frac = true_local - std::floor(true_local);
    const long double t_local = t - frac / static_cast<long double>(kDeviceTicksPerSecond);
    const long double truth = reference.Ticks(t_local);
    const long double truth_wrapped = std::fmod(truth, static_cast<long double>(kDeviceTimeWrap));
    const long double got = static_cast<long double>(r->ticks) + r->fraction;
    long double d = got - truth_wrapped;
    const long double wrap = static_cast<long double>(kDeviceTimeWrap);
    if (d > wrap / 2) d -= wrap;
    if (d < -wrap / 2) d += wrap;
    return static_cast<double>(d);
  }
};

ClockSyncOptions Options(double sigma_ticks = 9) {
  ClockSyncOptions o;
  o.timestamp_sigma_ticks = static_cast<Scalar>(sigma_ticks);
  return o;
}

TEST(ClockSyncTest, ExactClocksConvertExactlyAcrossWrap) {
  Rig rig;
  rig.reference = {static_cast<long double>(kDeviceTimeWrap) - 3.0e10L, -20, 0};  // wraps after ~0.5 s
  rig.anchor = {123456789.0L, 20, 0};
  ASSERT_TRUE(rig.sync.Configure(Options(0.3), kDistanceM).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kUnsynced);
  EXPECT_EQ(rig.sync.ToReference(rig.anchor.Stamp(0.01L)).status().code(), StatusCode::kUnavailable);
  double worst = 0;
  bool saw_interp = false, saw_extrap = false;
  for (int k = 0; k < 400; ++k) {  // 40 s: both counters wrap at least twice
    const long double t = 0.1L * k;
    ASSERT_TRUE(rig.SyncAt(t).ok()) << k;
    if (k < 1) continue;
    EXPECT_EQ(rig.sync.state(), ClockSyncState::kSynced);
    for (long double f : {-0.07L, -0.03L, 0.02L, 0.09L}) {
      bool interp = false;
      const Result<double> e = rig.ErrorAt(t + f, nullptr, &interp);
      ASSERT_TRUE(e.ok()) << e.status().message();
      (interp ? saw_interp : saw_extrap) = true;
      worst = std::fmax(worst, std::fabs(*e));
    }
  }
  EXPECT_TRUE(saw_interp);
  EXPECT_TRUE(saw_extrap);
  // Quantisation of the stamps (1 tick) dominates; the float build adds ~0.1 tick.
  EXPECT_LT(worst, kFloat ? 2.0 : 1.5);
  EXPECT_NEAR(rig.sync.rate_ppm(), -40.0 / (1 + 20e-6), 0.01);
}

// +/-20 ppm crystals with a rate drift, noisy stamps: the error stays within the stated sigma.
void RunDrift(bool estimate_drift, double drift_ppm_per_s, double rate_walk, double drift_walk, double* rms_out,
              double* nees_out) {
  double sum_sq = 0, sum_nees = 0;
  int n = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    Rig rig;
    rig.rng.seed(seed);
    std::uniform_real_distribution<double> ppm(-20, 20);
    rig.reference = {static_cast<long double>(seed) * 9.1e10L, ppm(rig.rng), 0};
    rig.anchor = {static_cast<long double>(seed) * 3.3e11L, ppm(rig.rng), drift_ppm_per_s};
    rig.noise_ticks = 9;
    ClockSyncOptions o = Options(9);
    o.estimate_drift = estimate_drift;
    o.rate_walk_ppm_per_sqrt_s = static_cast<Scalar>(rate_walk);
    o.drift_walk_ppm_per_s_sqrt_s = static_cast<Scalar>(drift_walk);
    ASSERT_TRUE(rig.sync.Configure(o, kDistanceM).ok());
    std::uniform_real_distribution<double> frac(0, 0.1);
    for (int k = 0; k < 300; ++k) {
      const long double t = 0.1L * k;
      ASSERT_TRUE(rig.SyncAt(t).ok()) << "seed " << seed << " sync " << k;
      if (k < 20) continue;  // settle
      double sigma = 0;
      const Result<double> e = rig.ErrorAt(t - frac(rig.rng), &sigma);  // between the last two syncs
      ASSERT_TRUE(e.ok());
      sum_sq += *e * *e;
      sum_nees += (*e * *e) / (sigma * sigma + 1.0 / 12);  // + stamp quantisation
      ++n;
    }
  }
  *rms_out = std::sqrt(sum_sq / n);
  *nees_out = sum_nees / n;
}

TEST(ClockSyncTest, TracksOffsetAndDriftWithinStatedSigma) {
  double rms = 0, nees = 0;
  // Stable crystals (tiny rate and drift walks), a steady 0.02 ppm/s drift: the drift state follows it and the
  // filter averages the 9-tick stamps over many syncs.
  RunDrift(true, 0.02, 0.00001, 0.00001, &rms, &nees);
  EXPECT_LT(rms, 4.0);
  EXPECT_GT(nees, 0.3);
  EXPECT_LT(nees, 2.0);
}

TEST(ClockSyncTest, DefaultRateWalkStaysConsistent) {
  double rms = 0, nees = 0;
  // The default rate walk (the simulator's crystals) trusts recent syncs: less averaging, but the
  // stated sigma still covers the error, and the error is below one raw stamp's.
  RunDrift(false, 0.02, 0.014, 0, &rms, &nees);
  EXPECT_LT(rms, 9.0);
  EXPECT_GT(nees, 0.3);
  EXPECT_LT(nees, 2.0);
}

TEST(ClockSyncTest, MissedSyncsReportLostAndReacquire) {
  Rig rig;
  rig.reference = {1e9L, 5, 0};
  rig.anchor = {7e11L, -12, 0};
  ASSERT_TRUE(rig.sync.Configure(Options(1), kDistanceM).ok());
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(rig.SyncAt(0.1L * k).ok());
  ASSERT_EQ(rig.sync.state(), ClockSyncState::kSynced);
  // No sync for 0.5 s (> max_gap_s = 0.35): a blink at 1.4 s finds the model lost.
  ASSERT_TRUE(rig.ErrorAt(1.2L).ok());
  EXPECT_EQ(rig.ErrorAt(1.4L).status().code(), StatusCode::kOutOfRange);
  rig.sync.CheckGap(rig.anchor.Stamp(1.4L));
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kLost);
  EXPECT_EQ(rig.ErrorAt(1.4L).status().code(), StatusCode::kUnavailable);
  // Syncs resume: one gives a base point, the second the rate.
  ASSERT_TRUE(rig.SyncAt(1.5L).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kUnsynced);
  ASSERT_TRUE(rig.SyncAt(1.6L).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kSynced);
  EXPECT_EQ(rig.sync.stats().resets, 1u);
  const Result<double> e = rig.ErrorAt(1.65L);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(std::fabs(*e), 3.0);
}

TEST(ClockSyncTest, GapInsideAddSyncRestartsAcquisition) {
  Rig rig;
  rig.reference = {1e9L, 5, 0};
  rig.anchor = {7e11L, -12, 0};
  ASSERT_TRUE(rig.sync.Configure(Options(1), kDistanceM).ok());
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(rig.SyncAt(0.1L * k).ok());
  ASSERT_TRUE(rig.SyncAt(1.0L).ok());  // 0.6 s after the last
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kUnsynced);
  EXPECT_EQ(rig.sync.stats().resets, 1u);
}

TEST(ClockSyncTest, OneBadSyncRejectedAJumpReportsLost) {
  Rig rig;
  rig.reference = {1e9L, 3, 0};
  rig.anchor = {7e11L, -9, 0};
  rig.noise_ticks = 5;
  ASSERT_TRUE(rig.sync.Configure(Options(5), kDistanceM).ok());
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(rig.SyncAt(0.1L * k).ok());
  // One sync 200 ticks (3 ns) late: rejected, still synced.
  rig.anchor.start += 200;
  EXPECT_EQ(rig.SyncAt(2.0L).code(), StatusCode::kOutOfRange);
  rig.anchor.start -= 200;
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kSynced);
  ASSERT_TRUE(rig.SyncAt(2.1L).ok());
  // The anchor's counter jumps by 1 ms (a reboot): three rejects, then lost.
  rig.anchor.start += 6.4e7L;
  EXPECT_FALSE(rig.SyncAt(2.2L).ok());
  EXPECT_FALSE(rig.SyncAt(2.3L).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kSynced);
  EXPECT_FALSE(rig.SyncAt(2.4L).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kLost);
  EXPECT_EQ(rig.sync.ToReference(rig.anchor.Stamp(2.45L)).status().code(), StatusCode::kUnavailable);
  ASSERT_TRUE(rig.SyncAt(2.5L).ok());
  ASSERT_TRUE(rig.SyncAt(2.6L).ok());
  EXPECT_EQ(rig.sync.state(), ClockSyncState::kSynced);
  const Result<double> e = rig.ErrorAt(2.62L);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(std::fabs(*e), 20.0);
  EXPECT_EQ(rig.sync.stats().rejected, 4u);
}

TEST(ClockSyncTest, RateStepIsFollowedNotLost) {
  // A crystal that changes rate by 0.3 ppm at once (a temperature step): the first sync after it
  // may fail the gate, the model widens its rate and follows; it never turns lost.
  Rig rig;
  rig.reference = {1e9L, 2, 0};
  rig.anchor = {7e11L, -6, 0};
  rig.noise_ticks = 3;
  ClockSyncOptions o = Options(3);
  o.rate_walk_ppm_per_sqrt_s = Scalar(0.001);  // a stable crystal: the step is a surprise
  ASSERT_TRUE(rig.sync.Configure(o, kDistanceM).ok());
  for (int k = 0; k < 30; ++k) ASSERT_TRUE(rig.SyncAt(0.1L * k).ok());
  // From t = 3 s the anchor runs 0.3 ppm faster: ticks continue continuously.
  const TestClock before = rig.anchor;
  rig.anchor.ppm = before.ppm + 0.3L;
  rig.anchor.start = before.Ticks(3.0L) - (rig.anchor.Ticks(3.0L) - rig.anchor.start);
  int rejected = 0;
  for (int k = 30; k < 60; ++k) {
    if (!rig.SyncAt(0.1L * k).ok()) ++rejected;
    ASSERT_NE(rig.sync.state(), ClockSyncState::kLost) << k;
  }
  EXPECT_LE(rejected, 2);
  const Result<double> e = rig.ErrorAt(5.85L);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(std::fabs(*e), 8.0);
  EXPECT_NEAR(rig.sync.rate_ppm(), (1 + 2e-6) / (1 + (-6 + 0.3) * 1e-6) * 1e6 - 1e6, 0.05);
}

TEST(ClockSyncTest, RejectsBadOptionsAndUnconfiguredUse) {
  ClockSync s;
  EXPECT_EQ(s.AddSync(SyncObservation{}).code(), StatusCode::kFailedPrecondition);
  ClockSyncOptions o;
  o.max_gap_s = 9;
  EXPECT_EQ(s.Configure(o, 10).code(), StatusCode::kInvalidArgument);
  o = ClockSyncOptions{};
  o.timestamp_sigma_ticks = 0;
  EXPECT_EQ(s.Configure(o, 10).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.Configure(ClockSyncOptions{}, -1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.Configure(ClockSyncOptions{}, std::nan("")).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(s.Configure(ClockSyncOptions{}, 10).ok());
}

TEST(ClockSyncTest, ReferenceTimeDiffIsWrapSafe) {
  ReferenceTime a, b;
  a.ticks = 100;
  a.fraction = Scalar(0.25);
  b.ticks = kDeviceTimeWrap - 50;
  b.fraction = Scalar(-0.25);
  EXPECT_NEAR(ReferenceTimeDiffTicks(a, b), 150.5, 1e-3);
  EXPECT_NEAR(ReferenceTimeDiffTicks(b, a), -150.5, 1e-3);
}

}  // namespace
}  // namespace uwb
