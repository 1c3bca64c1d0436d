#include "core/ranging/twr.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace uwb {
namespace {

constexpr double kPpm = 1e-6;

// A synthetic exchange. Time unit: ticks of an ideal clock ("true ticks"). A clock with offset e reads
// origin + t * (1 + e) at true time t. The tag (A) sends the poll at t = 0.
struct Exchange {
  double tof = 0;        // true one-way time of flight
  double e_a = 0;        // tag clock offset
  double e_b = 0;        // anchor clock offset
  double db_true = 0;    // anchor reply time, true ticks
  double da_true = 0;    // tag reply time, true ticks
  // Counter readings at t = 0: a whole part (wrapped to 40 bits when stamped) plus a sub-tick phase,
  // kept apart so that moving the whole part never changes how a reading rounds.
  uint64_t origin_a = 0;
  double phase_a = 0;
  uint64_t origin_b = 0;
  double phase_b = 0;

  uint64_t StampA(double t) const { return Stamp(origin_a, phase_a + t * (1.0 + e_a)); }
  uint64_t StampB(double t) const { return Stamp(origin_b, phase_b + t * (1.0 + e_b)); }

  // Event times, true ticks.
  double PollTx() const { return 0.0; }
  double PollRx() const { return tof; }
  double RespTx() const { return tof + db_true; }
  double RespRx() const { return 2 * tof + db_true; }
  double FinalTx() const { return RespRx() + da_true; }
  double FinalRx() const { return FinalTx() + tof; }

  // Exact (sub-tick) intervals in each device's ticks.
  TwrIntervals ExactIntervals() const {
    TwrIntervals iv;
    iv.round_a_ticks = (RespRx() - PollTx()) * (1.0 + e_a);
    iv.reply_b_ticks = (RespTx() - PollRx()) * (1.0 + e_b);
    iv.round_b_ticks = (FinalRx() - RespTx()) * (1.0 + e_b);
    iv.reply_a_ticks = (FinalTx() - RespRx()) * (1.0 + e_a);
    return iv;
  }

  // 40-bit timestamps, rounded to the nearest tick as a radio would.
  static uint64_t Stamp(uint64_t whole, double offset) {
    return DeviceTimeAdd(whole, std::llround(offset));
  }
  DsTwrTimestamps Timestamps() const {
    DsTwrTimestamps ts;
    ts.poll_tx_by_tag = StampA(PollTx());
    ts.poll_rx_by_anchor = StampB(PollRx());
    ts.response_tx_by_anchor = StampB(RespTx());
    ts.response_rx_by_tag = StampA(RespRx());
    ts.final_tx_by_tag = StampA(FinalTx());
    ts.final_rx_by_anchor = StampB(FinalRx());
    return ts;
  }
  SsTwrTimestamps SsTimestamps() const {
    const DsTwrTimestamps ds = Timestamps();
    return {ds.poll_tx_by_tag, ds.poll_rx_by_anchor, ds.response_tx_by_anchor,
            ds.response_rx_by_tag};
  }

  // Theory (derivations in twr.h), errors in true ticks.
  double SsUncorrectedError() const { return tof * e_a + db_true * (e_a - e_b) / 2.0; }
  double SsCorrectedError() const { return tof * e_a; }
  double DsSymmetricError() const {
    return tof * (e_a + e_b) / 2.0 + (e_a - e_b) * (db_true - da_true) / 4.0;
  }
  double DsAsymmetricError() const {
    return tof * ((1.0 + e_a) * (1.0 + e_b) / (1.0 + (e_a + e_b) / 2.0) - 1.0);
  }
};

// The grid of the issue: relative offsets -40..+40 ppm, reply times 0.2..10 ms, indoor distances.
const double kRelativePpm[] = {-40, -25, -10, -1, 0, 1, 10, 25, 40};
const double kReplyMs[] = {0.2, 0.45, 1.0, 3.0, 10.0};
const double kDistancesM[] = {0.3, 3.0, 12.0, 30.0};
// How the relative offset is split between the clocks: eA = split * rel, eB = eA + rel.
const double kSplits[] = {-1.0, -0.5, 0.0};

template <typename F>
void ForEachExchange(F&& f) {
  for (double rel : kRelativePpm) {
    for (double split : kSplits) {
      for (double db_ms : kReplyMs) {
        for (double da_ms : kReplyMs) {
          for (double d_m : kDistancesM) {
            Exchange x;
            x.tof = MetresToDeviceTicks(d_m);
            x.e_a = split * rel * kPpm;
            x.e_b = x.e_a + rel * kPpm;
            x.db_true = SecondsToDeviceTicks(db_ms * 1e-3);
            x.da_true = SecondsToDeviceTicks(da_ms * 1e-3);
            // Both counters wrap in the middle of the exchange.
            x.origin_a = kDeviceTimeWrap - static_cast<uint64_t>(0.5 * x.db_true) - 1234;
            x.phase_a = 0.25;
            x.origin_b = kDeviceTimeWrap - static_cast<uint64_t>(0.7 * x.da_true) - 98765;
            x.phase_b = 0.6;
            f(x);
          }
        }
      }
    }
  }
}

constexpr double kMm = 1e-3;

TEST(TwrTest, AsymmetricDsTwrBelow1mmAcrossGrid) {
  double worst_m = 0;
  int cases = 0;
  ForEachExchange([&](const Exchange& x) {
    const Result<TofResult> r = DsTwrTofAsymmetric(x.ExactIntervals());
    ASSERT_TRUE(r.ok()) << r.status().message();
    const double err_ticks = r->tof_ticks - x.tof;
    EXPECT_NEAR(err_ticks, x.DsAsymmetricError(), 1e-6);
    const double err_m = RangeMFromTofTicks(err_ticks);
    EXPECT_LT(std::fabs(err_m), 1 * kMm) << "rel " << (x.e_b - x.e_a) / kPpm;
    worst_m = std::fmax(worst_m, std::fabs(err_m));
    ++cases;
  });
  EXPECT_GT(cases, 2000);
  // 30 m, eA = -40 ppm, eB = 0 (or eA = 0, eB = 40 ppm): tau * 20 ppm = 2 ps = 0.6 mm.
  EXPECT_GT(worst_m, 0.4 * kMm);
  RecordProperty("asymmetric_worst_error_mm", worst_m / kMm);
}

TEST(TwrTest, TimestampsAcrossWrapGiveTheSameAnswerAsWithoutWrap) {
  ForEachExchange([&](const Exchange& x) {
    Exchange shifted = x;  // same sub-tick phases, counters far from the wrap
    shifted.origin_a -= kDeviceTimeWrap / 2;
    shifted.origin_b -= kDeviceTimeWrap / 2;
    const DsTwrTimestamps wrapped_ts = x.Timestamps();
    ASSERT_LT(wrapped_ts.response_rx_by_tag, wrapped_ts.poll_tx_by_tag);  // the wrap is crossed
    const Result<TofResult> wrapped = DsTwrTofAsymmetric(wrapped_ts);
    const Result<TofResult> plain = DsTwrTofAsymmetric(shifted.Timestamps());
    ASSERT_TRUE(wrapped.ok()) << wrapped.status().message();
    ASSERT_TRUE(plain.ok());
    EXPECT_EQ(wrapped->tof_ticks, plain->tof_ticks);
    // Whole-tick timestamps add quantisation: each interval is off by < 1 tick and the partial
    // derivatives of the asymmetric formula sum to 1 in magnitude, so the extra error is < 1 tick.
    EXPECT_LT(std::fabs(wrapped->tof_ticks - x.tof - x.DsAsymmetricError()), 1.0);
  });
}

TEST(TwrTest, QuantisedAsymmetricDsTwrIsUnbiased) {
  // Random sub-tick phases: the quantisation averages out; its spread is a fraction of a tick.
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> phase(0.0, 1.0);
  double sum_m = 0, sum_sq_m = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    Exchange x;
    x.tof = MetresToDeviceTicks(7.5);
    x.e_a = -10 * kPpm;
    x.e_b = 15 * kPpm;
    x.db_true = SecondsToDeviceTicks(0.9e-3);
    x.da_true = SecondsToDeviceTicks(0.7e-3);
    x.origin_a = kDeviceTimeWrap - 1000000;
    x.phase_a = phase(rng);
    x.origin_b = 500000000;
    x.phase_b = phase(rng);
    const Result<TofResult> r = DsTwrTofAsymmetric(x.Timestamps());
    ASSERT_TRUE(r.ok());
    const double e = RangeMFromTofTicks(r->tof_ticks - x.tof);
    sum_m += e;
    sum_sq_m += e * e;
  }
  const double mean = sum_m / n;
  const double rms = std::sqrt(sum_sq_m / n);
  EXPECT_LT(std::fabs(mean), 0.2 * kMm);
  EXPECT_LT(rms, 0.5 * kMetresPerDeviceTick);
}

TEST(TwrTest, SymmetricDsTwrMatchesTheory) {
  double worst_m = 0;
  ForEachExchange([&](const Exchange& x) {
    const Result<TofResult> r = DsTwrTofSymmetric(x.ExactIntervals());
    if (!r.ok()) {
      // Very asymmetric replies with 40 ppm push the estimate out of the plausible range.
      EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange);
      EXPECT_GT(std::fabs(x.DsSymmetricError()), MetresToDeviceTicks(5.0));
      return;
    }
    EXPECT_NEAR(r->tof_ticks - x.tof, x.DsSymmetricError(), 1e-6);
    worst_m = std::fmax(worst_m, std::fabs(RangeMFromTofTicks(r->tof_ticks - x.tof)));
  });
  // 40 ppm and replies of 10 ms vs 0.2 ms: 40e-6 * 9.8 ms / 4 = 98 ns, about 29 m.
  EXPECT_GT(worst_m, 25.0);
  // Equal replies: only the tau*(eA + eB)/2 term is left.
  Exchange x;
  x.tof = MetresToDeviceTicks(10.0);
  x.e_a = -20 * kPpm;
  x.e_b = 20 * kPpm;
  x.db_true = x.da_true = SecondsToDeviceTicks(1e-3);
  const Result<TofResult> r = DsTwrTofSymmetric(x.ExactIntervals());
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->tof_ticks, x.tof, 1e-6);
}

TEST(TwrTest, SsTwrUncorrectedMatchesTheory) {
  ForEachExchange([&](const Exchange& x) {
    const Result<TofResult> exact = SsTwrTof(x.ExactIntervals());
    const double theory = x.SsUncorrectedError();
    if (!exact.ok()) {
      EXPECT_EQ(exact.status().code(), StatusCode::kOutOfRange);
      EXPECT_LT(RangeMFromTofTicks(x.tof + theory), -5.0);
      return;
    }
    EXPECT_NEAR(exact->tof_ticks - x.tof, theory, 1e-6);
    const Result<TofResult> stamped = SsTwrTof(x.SsTimestamps());
    ASSERT_TRUE(stamped.ok());
    // Ra and Db are each within 1 tick of exact; ToF = (Ra - Db)/2 is within 1 tick.
    EXPECT_LE(std::fabs(stamped->tof_ticks - x.tof - theory), 1.0);
  });
  // The reference example: 10 ppm relative offset and a 450 us reply: 2.25 ns, 0.67 m short.
  Exchange x;
  x.tof = MetresToDeviceTicks(5.0);
  x.e_a = 0;
  x.e_b = 10 * kPpm;
  x.db_true = SecondsToDeviceTicks(450e-6);
  const Result<TofResult> r = SsTwrTof(x.ExactIntervals());
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(DeviceTicksToSeconds(r->tof_ticks - x.tof) * 1e9, -2.25, 1e-6);
  EXPECT_NEAR(r->range_m - 5.0, -0.6745, 1e-3);
}

TEST(TwrTest, SsTwrCorrectedRemovesClockError) {
  double worst_exact_m = 0;
  ForEachExchange([&](const Exchange& x) {
    const double c = ExactClockOffsetRatio(x.e_b, x.e_a);
    const Result<TofResult> r = SsTwrTofCorrected(x.ExactIntervals(), c);
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_NEAR(r->tof_ticks - x.tof, x.SsCorrectedError(), 1e-6);
    worst_exact_m = std::fmax(worst_exact_m, std::fabs(RangeMFromTofTicks(r->tof_ticks - x.tof)));

    // c as the radio reports it: COE_PPM quantised to 2^-26. Residual bound:
    // |tau*eA| + Db*(half an LSB)/2 + one tick of timestamp quantisation.
    const double coe = std::round(c * 67108864.0);
    ASSERT_LT(std::fabs(coe), 4096.0);  // fits the 13-bit signed field
    const double c_q = ClockOffsetRatioFromCoePpm(static_cast<int16_t>(coe));
    const Result<TofResult> q = SsTwrTofCorrected(x.SsTimestamps(), c_q);
    ASSERT_TRUE(q.ok());
    const double bound = std::fabs(x.tof * x.e_a) + x.db_true * (0.5 / 67108864.0) / 2.0 + 1.0;
    EXPECT_LE(std::fabs(q->tof_ticks - x.tof), bound);
  });
  EXPECT_LT(worst_exact_m, 1.5 * kMm);  // tau*eA at 30 m and 40 ppm: 4 ps = 1.2 mm
}

TEST(TwrTest, SsTwrCorrectionResidualFollowsOffsetNoise) {
  // COE_PPM noise of 0.03 ppm (seen on a DWM3000EVB): residual sigma = Db * sigma_c / 2.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03 * kPpm);
  Exchange x;
  x.tof = MetresToDeviceTicks(8.0);
  x.e_a = 12 * kPpm;
  x.e_b = -17 * kPpm;
  x.db_true = SecondsToDeviceTicks(3e-3);
  const double c = ExactClockOffsetRatio(x.e_b, x.e_a);
  double sum_sq = 0;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    const Result<TofResult> r = SsTwrTofCorrected(x.ExactIntervals(), c + noise(rng));
    ASSERT_TRUE(r.ok());
    const double e = r->tof_ticks - x.tof - x.SsCorrectedError();
    sum_sq += e * e;
  }
  const double sigma_expected = x.db_true * (1 + x.e_b) * 0.03 * kPpm / 2.0;  // 45 ps, 13.5 mm
  EXPECT_NEAR(std::sqrt(sum_sq / n) / sigma_expected, 1.0, 0.05);
}

TEST(TwrTest, SsTwrCorrectionSignIsPinned) {
  // Responder 20 ppm fast: c > 0; using -c doubles the error instead of removing it.
  Exchange x;
  x.tof = MetresToDeviceTicks(4.0);
  x.e_b = 20 * kPpm;
  x.db_true = SecondsToDeviceTicks(500e-6);
  const double c = ExactClockOffsetRatio(x.e_b, x.e_a);
  EXPECT_GT(c, 0.0);
  const Result<TofResult> right = SsTwrTofCorrected(x.ExactIntervals(), c);
  const Result<TofResult> wrong = SsTwrTofCorrected(x.ExactIntervals(), -c);
  ASSERT_TRUE(right.ok());
  ASSERT_TRUE(wrong.ok());
  EXPECT_NEAR(right->range_m, 4.0, 1e-6);
  EXPECT_NEAR(wrong->tof_ticks - x.tof, 2.0 * x.SsUncorrectedError(), 1e-3);
}

TEST(TwrTest, DelayedTxTruncation) {
  // The anchor answers a fixed delay after the poll; the low 9 bits of the request are dropped.
  constexpr uint32_t kAntennaDelay = 16385;
  const double e_a = 5 * kPpm, e_b = -5 * kPpm;
  const double tof = MetresToDeviceTicks(6.0);
  const uint64_t poll_tx_a = kDeviceTimeWrap - 100000;  // tag counter, wraps during the exchange
  const uint64_t origin_b = 777777777;
  // Tag sends at true time 0; anchor timestamps the poll.
  const double poll_rx_b = static_cast<double>(origin_b) + tof * (1 + e_b);
  const uint64_t poll_rx_ts = WrapDeviceTime(static_cast<uint64_t>(std::llround(poll_rx_b)));
  const uint64_t requested = (poll_rx_ts + 28000000) | 511u;  // ~438 us, low 9 bits all ones
  ASSERT_EQ(requested & 511u, 511u);
  const uint64_t actual = DelayedTxTimestamp(requested, kAntennaDelay);
  EXPECT_EQ(actual, requested - 511 + kAntennaDelay);
  // True time of the actual TX at the antenna, then the response arrives at the tag.
  const double resp_tx_true = (static_cast<double>(actual) - static_cast<double>(origin_b)) / (1 + e_b);
  const double resp_rx_a = static_cast<double>(poll_tx_a) + (resp_tx_true + tof) * (1 + e_a);
  SsTwrTimestamps ts;
  ts.poll_tx_by_tag = poll_tx_a;
  ts.poll_rx_by_anchor = poll_rx_ts;
  ts.response_tx_by_anchor = actual;
  ts.response_rx_by_tag = WrapDeviceTime(static_cast<uint64_t>(std::llround(resp_rx_a)));
  const double c = ExactClockOffsetRatio(e_b, e_a);
  const Result<TofResult> good = SsTwrTofCorrected(ts, c);
  ASSERT_TRUE(good.ok());
  EXPECT_LT(std::fabs(good->range_m - 6.0), kMetresPerDeviceTick);

  ts.response_tx_by_anchor = requested + kAntennaDelay;  // the mistake
  const Result<TofResult> bad = SsTwrTofCorrected(ts, c);
  ASSERT_TRUE(bad.ok());
  EXPECT_NEAR(DeviceTicksToSeconds(511) * 1e9, 7.997, 1e-3);  // the 8 ns
  EXPECT_NEAR(bad->range_m - 6.0, -RangeMFromTofTicks(511 / 2.0), kMetresPerDeviceTick);
  EXPECT_LT(bad->range_m - 6.0, -1.19);
}

TEST(TwrTest, AntennaDelays) {
  // Antenna-referenced timestamps of an ideal exchange, then the raw digital ones the radio reports
  // when its delay registers are zero: TX stamped earlier, RX stamped later than the antenna event.
  Exchange x;
  x.tof = MetresToDeviceTicks(3.0);
  x.db_true = SecondsToDeviceTicks(1e-3);
  x.da_true = SecondsToDeviceTicks(2e-3);
  x.origin_a = kDeviceTimeWrap - 10;
  x.origin_b = 5;
  const DsTwrTimestamps at_antenna = x.Timestamps();
  const AntennaDelays tag{16400, 16380};
  const AntennaDelays anchor{16420, 16360};
  DsTwrTimestamps raw;
  raw.poll_tx_by_tag = DeviceTimeAdd(at_antenna.poll_tx_by_tag, -int64_t{tag.tx_ticks});
  raw.poll_rx_by_anchor = DeviceTimeAdd(at_antenna.poll_rx_by_anchor, anchor.rx_ticks);
  raw.response_tx_by_anchor = DeviceTimeAdd(at_antenna.response_tx_by_anchor, -int64_t{anchor.tx_ticks});
  raw.response_rx_by_tag = DeviceTimeAdd(at_antenna.response_rx_by_tag, tag.rx_ticks);
  raw.final_tx_by_tag = DeviceTimeAdd(at_antenna.final_tx_by_tag, -int64_t{tag.tx_ticks});
  raw.final_rx_by_anchor = DeviceTimeAdd(at_antenna.final_rx_by_anchor, anchor.rx_ticks);

  const Result<TofResult> uncorrected = DsTwrTofAsymmetric(raw);
  ASSERT_TRUE(uncorrected.ok());
  // Every delay lengthens the measured flight: ToF grows by (sum of the four delays)/2.
  const double sum = tag.tx_ticks + tag.rx_ticks + anchor.tx_ticks + anchor.rx_ticks;
  EXPECT_NEAR(uncorrected->tof_ticks - x.tof, sum / 2.0, 1.0);
  EXPECT_GT(uncorrected->range_m, 150.0);  // ~256 ns per device: why calibration matters

  const DsTwrTimestamps fixed = ApplyAntennaDelays(raw, tag, anchor);
  EXPECT_EQ(fixed.poll_tx_by_tag, at_antenna.poll_tx_by_tag);
  EXPECT_EQ(fixed.final_rx_by_anchor, at_antenna.final_rx_by_anchor);
  const Result<TofResult> corrected = DsTwrTofAsymmetric(fixed);
  ASSERT_TRUE(corrected.ok());
  EXPECT_NEAR(corrected->range_m, 3.0, kMetresPerDeviceTick);

  const SsTwrTimestamps ss_raw{raw.poll_tx_by_tag, raw.poll_rx_by_anchor, raw.response_tx_by_anchor,
                               raw.response_rx_by_tag};
  const SsTwrTimestamps ss_fixed = ApplyAntennaDelays(ss_raw, tag, anchor);
  EXPECT_EQ(ss_fixed.response_rx_by_tag, at_antenna.response_rx_by_tag);
  EXPECT_EQ(ApplyRxAntennaDelay(10, 16385), kDeviceTimeWrap - 16375);
  EXPECT_EQ(ApplyTxAntennaDelay(kDeviceTimeWrap - 1, 16385), 16384u);
}

TEST(TwrTest, RejectsBadIntervals) {
  TwrIntervals ok_iv{SecondsToDeviceTicks(1e-3) + 200, SecondsToDeviceTicks(1e-3),
                     SecondsToDeviceTicks(2e-3) + 200, SecondsToDeviceTicks(2e-3)};
  ASSERT_TRUE(DsTwrTofAsymmetric(ok_iv).ok());
  ASSERT_TRUE(SsTwrTof(ok_iv).ok());

  TwrIntervals neg = ok_iv;
  neg.reply_a_ticks = -5;
  EXPECT_EQ(DsTwrTofAsymmetric(neg).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DsTwrTofSymmetric(neg).status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(SsTwrTof(neg).ok());  // SS-TWR does not use Da

  TwrIntervals zero = ok_iv;
  zero.round_a_ticks = 0;
  EXPECT_EQ(SsTwrTof(zero).status().code(), StatusCode::kInvalidArgument);
  TwrIntervals nan = ok_iv;
  nan.reply_b_ticks = std::nan("");
  EXPECT_EQ(SsTwrTofCorrected(nan, 0.0).status().code(), StatusCode::kInvalidArgument);
  TwrIntervals huge = ok_iv;
  huge.round_b_ticks = SecondsToDeviceTicks(0.6);  // over max_interval_s
  EXPECT_EQ(DsTwrTofAsymmetric(huge).status().code(), StatusCode::kInvalidArgument);
  TwrLimits relaxed;
  relaxed.max_interval_s = 1.0;
  relaxed.max_range_m = 1e9;
  relaxed.min_range_m = -1e9;
  EXPECT_TRUE(DsTwrTofAsymmetric(huge, relaxed).ok());

  // Reply longer than the round trip: a negative flight far beyond noise.
  TwrIntervals backwards = ok_iv;
  backwards.reply_b_ticks = backwards.round_a_ticks + 10000;
  EXPECT_EQ(SsTwrTof(backwards).status().code(), StatusCode::kOutOfRange);
  // A slightly negative range (antenna-delay error at short distance) is kept.
  TwrIntervals short_range = ok_iv;
  short_range.reply_b_ticks = short_range.round_a_ticks + 100;
  const Result<TofResult> small_neg = SsTwrTof(short_range);
  ASSERT_TRUE(small_neg.ok());
  EXPECT_LT(small_neg->range_m, 0.0);

  EXPECT_EQ(SsTwrTofCorrected(ok_iv, 2e-3).status().code(), StatusCode::kInvalidArgument);

  // Timestamps: the response "before" the poll is a negative interval.
  SsTwrTimestamps ts{1000, 50, 5000, 900};
  EXPECT_EQ(SsTwrTof(ts).status().code(), StatusCode::kInvalidArgument);
  DsTwrTimestamps ds{0, 0, 100, 300, 200, 400};  // final before response RX
  EXPECT_EQ(DsTwrIntervals(ds).status().code(), StatusCode::kInvalidArgument);
}

TEST(TwrTest, CoePpmScale) {
  EXPECT_NEAR(ClockOffsetRatioFromCoePpm(1) / kPpm, 0.0149, 1e-4);
  EXPECT_NEAR(ClockOffsetRatioFromCoePpm(-4096) / kPpm, -61.035, 1e-3);
  // The exact ratio and the first-order (eB - eA) differ by less than one LSB at +/-40 ppm.
  const double exact = ExactClockOffsetRatio(40 * kPpm, 0.0);
  EXPECT_LT(std::fabs(exact - 40 * kPpm), ClockOffsetRatioFromCoePpm(1));
}

}  // namespace
}  // namespace uwb
