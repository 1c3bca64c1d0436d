// SimRadio + Medium: timestamps, listening, collisions, propagation, PER, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "core/common/scalar.h"
#include "core/ranging/range_bias.h"
#include "core/time/device_time.h"
#include "firmware/sim/airtime.h"
#include "firmware/sim/medium.h"
#include "firmware/sim/radio_event_log_testutil.h"
#include "firmware/sim/sim_radio.h"

namespace uwb::sim {
namespace {

class MediumTest : public ::testing::Test {
 protected:
  void Make(const ChannelParams& p, std::vector<Wall> walls = {}, uint64_t seed = 7) {
    medium = std::make_unique<Medium>(q, p, std::move(walls), std::vector<Box>{}, seed);
  }
  SimRadio& Add(uint32_t id, Eigen::Vector3d pos, double ppm = 0, uint64_t start_ticks = 0,
                const std::function<void(SimRadioParams&)>& tweak = {}) {
    SimRadioParams rp;
    rp.id = id;
    rp.clock.initial_ppm = ppm;
    rp.clock.start_ticks = start_ticks;
    rp.clock.seed = id;
    rp.position = [pos](int64_t) { return pos; };
    if (tweak) tweak(rp);
    radios.push_back(std::make_unique<SimRadio>(*medium, rp));
    recs.push_back(std::make_unique<RadioEventLog>());
    recs.back()->q = &q;
    radios.back()->SetEventSink(recs.back().get());
    return *radios.back();
  }
  // One SS-TWR exchange initiated by radio i to radio j with reply delay `reply_us`; returns the
  // range in m from (Ra - Db * (1 - c)) / 2 using the initiator's clock offset readout, or NaN.
  double SsTwr(size_t i, size_t j, double reply_us = 500, bool correct = true) {
    SimRadio& a = *radios[i];
    SimRadio& b = *radios[j];
    uint64_t poll_rx = 0, resp_tx = 0;
    bool got = false;
    recs[j]->on = [&](hal::RadioEvent e) {
      if (e != hal::RadioEvent::kPacketReceived) return;
      poll_rx = b.RxTimestamp();
      hal::TxRequest r;
      r.delayed = true;
      r.tx_time_ticks = DeviceTimeAdd(poll_rx, static_cast<int64_t>(reply_us * 63897.6));
      const uint8_t resp[4] = {2, 0, 0, 0};
      ASSERT_TRUE(b.Transmit(resp, sizeof resp, r).ok());
      resp_tx = b.TxTimestamp();
    };
    recs[i]->on = [&](hal::RadioEvent e) { got |= e == hal::RadioEvent::kPacketReceived; };
    EXPECT_TRUE(b.StartReceive(0).ok());
    hal::TxRequest poll;
    poll.rx_after_tx = true;
    poll.rx_timeout_us = static_cast<uint32_t>(reply_us + 1000);
    const uint8_t msg[4] = {1, 0, 0, 0};
    EXPECT_TRUE(a.Transmit(msg, sizeof msg, poll).ok());
    const uint64_t poll_tx = a.TxTimestamp();
    q.RunUntil(q.now_ps() + 3 * kPsPerMs);
    recs[i]->on = nullptr;
    recs[j]->on = nullptr;
    if (!got) return std::nan("");
    const double ra = static_cast<double>(DeviceTimeDiff(a.RxTimestamp(), poll_tx));
    const double db = static_cast<double>(DeviceTimeDiff(resp_tx, poll_rx));
    const double c = correct ? a.ReadRxDiagnostics().clock_offset_ppm * 1e-6 : 0.0;
    return DeviceTicksToMetres((ra - db * (1 - c)) / 2);
  }

  EventQueue q;
  std::unique_ptr<Medium> medium;
  std::vector<std::unique_ptr<SimRadio>> radios;
  std::vector<std::unique_ptr<RadioEventLog>> recs;
};

const uint8_t kPayload[10] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};

TEST_F(MediumTest, DelayedTxTruncatesAndTimestampsApplyAntennaDelays) {
  // True delays differ from the configured ones: the reported stamps use the configured values,
  // the physics the true ones.
  Make(QuietChannel());
  const uint64_t start_b = 777777;
  SimRadioParams p1;
  p1.id = 1;
  p1.clock.start_ticks = 1000;
  p1.true_tx_antenna_delay_ticks = 16400.0;
  p1.position = [](int64_t) { return Eigen::Vector3d(0, 0, 0); };
  SimRadioParams p2;
  p2.id = 2;
  p2.clock.start_ticks = start_b;
  p2.true_rx_antenna_delay_ticks = 16370.0;
  p2.position = [](int64_t) { return Eigen::Vector3d(9, 0, 0); };
  SimRadio tx(*medium, p1);
  SimRadio rx(*medium, p2);
  RadioEventLog rec_tx, rec_rx;
  rec_tx.q = rec_rx.q = &q;
  tx.SetEventSink(&rec_tx);
  rx.SetEventSink(&rec_rx);
  tx.SetAntennaDelays(16385, 16385);
  rx.SetAntennaDelays(16385, 16385);

  ASSERT_TRUE(rx.StartReceive(0).ok());
  hal::TxRequest r;
  r.delayed = true;
  r.tx_time_ticks = DeviceTimeAdd(tx.DeviceTime(), 64'000'000 + 300);  // ~1 ms, not a multiple of 512
  ASSERT_TRUE(tx.Transmit(kPayload, sizeof kPayload, r).ok());
  const uint64_t digital = DelayedTxTime(r.tx_time_ticks);
  EXPECT_EQ(digital % 512, 0u);
  EXPECT_EQ(tx.TxTimestamp(), WrapDeviceTime(digital + 16385));
  q.RunUntil(2 * kPsPerMs);
  ASSERT_EQ(rec_tx.Count(hal::RadioEvent::kPacketSent), 1);
  ASSERT_EQ(rec_rx.Count(hal::RadioEvent::kPacketReceived), 1);
  uint8_t buf[32];
  ASSERT_EQ(rx.ReadRxFrame(buf, sizeof buf), sizeof kPayload);
  EXPECT_EQ(buf[9], 10);
  // Both clocks at 0 ppm: RMARKER leaves at (digital + 16400 - 1000) ticks of true time, arrives
  // 9 m later, is seen 16370 ticks after arrival, reported minus 16385.
  const double arrive_ticks = static_cast<double>(digital) + 16400.0 - 1000.0 + MetresToDeviceTicks(9.0);
  const double expected = arrive_ticks + static_cast<double>(start_b) + 16370.0 - 16385.0;
  EXPECT_NEAR(static_cast<double>(rx.RxTimestamp()), expected, 1.5);
}

TEST_F(MediumTest, LateDelayedTxIsRefused) {
  Make(QuietChannel());
  SimRadio& a = Add(1, {0, 0, 0});
  q.RunUntil(kPsPerMs);
  hal::TxRequest r;
  r.delayed = true;
  r.tx_time_ticks = DeviceTimeAdd(a.DeviceTime(), -1000);
  EXPECT_EQ(a.Transmit(kPayload, sizeof kPayload, r).code(), StatusCode::kFailedPrecondition);
  r.tx_time_ticks = DeviceTimeAdd(a.DeviceTime(), 1000);  // less than the SHR ahead
  EXPECT_EQ(a.Transmit(kPayload, sizeof kPayload, r).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(medium->counters().late_tx, 2u);
  q.RunUntil(2 * kPsPerMs);
  EXPECT_EQ(medium->counters().frames_sent, 0u);
  EXPECT_TRUE(recs[0]->events.empty());
}

TEST_F(MediumTest, FrameNotReceivedUnlessListeningForTheWholeFrame) {
  Make(QuietChannel());
  SimRadio& a = Add(1, {0, 0, 0});
  SimRadio& b = Add(2, {5, 0, 0});
  // Not listening at all.
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(kPsPerMs);
  EXPECT_EQ(recs[0]->Count(hal::RadioEvent::kPacketSent), 1);
  EXPECT_TRUE(recs[1]->events.empty());
  EXPECT_EQ(medium->counters().missed_not_listening, 1u);
  // RX enabled in the middle of the frame: missed.
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + 50 * kPsPerUs);
  ASSERT_TRUE(b.StartReceive(0).ok());
  q.RunUntil(q.now_ps() + kPsPerMs);
  EXPECT_TRUE(recs[1]->events.empty());
  // RX turned off in the middle of the frame: missed.
  ASSERT_TRUE(b.StartReceive(0).ok());
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + 100 * kPsPerUs);
  b.Idle();
  q.RunUntil(q.now_ps() + kPsPerMs);
  EXPECT_TRUE(recs[1]->events.empty());
  // Listening for the whole frame: received.
  ASSERT_TRUE(b.StartReceive(0).ok());
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + kPsPerMs);
  EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kPacketReceived), 1);
  EXPECT_EQ(medium->counters().frames_received, 1u);
}

TEST_F(MediumTest, OtherChannelOrCodeIsNotHeard) {
  Make(QuietChannel());
  SimRadio& a = Add(1, {0, 0, 0});
  SimRadio& b = Add(2, {5, 0, 0});
  hal::PhyConfig other;
  other.preamble_code = 10;
  ASSERT_TRUE(b.Configure(other).ok());
  ASSERT_TRUE(b.StartReceive(0).ok());
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(kPsPerMs);
  EXPECT_TRUE(recs[1]->events.empty());
}

TEST_F(MediumTest, ReceiveTimeoutFiresWhenNothingArrives) {
  Make(QuietChannel());
  SimRadio& b = Add(2, {5, 0, 0}, 10.0);
  ASSERT_TRUE(b.StartReceive(200).ok());
  q.RunUntil(kPsPerMs);
  ASSERT_EQ(recs[0]->events.size(), 1u);
  EXPECT_EQ(recs[0]->events[0].second, hal::RadioEvent::kReceiveTimeout);
  // 200 us of a clock 10 ppm fast is 200 us / (1 + 1e-5) of true time.
  EXPECT_NEAR(static_cast<double>(recs[0]->events[0].first), 200e6 / (1 + 1e-5), 2);
}

TEST_F(MediumTest, TransmittingBoardDoesNotReceive) {
  Make(QuietChannel());
  SimRadio& a = Add(1, {0, 0, 0});
  SimRadio& c = Add(3, {0, 4, 0});
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  ASSERT_TRUE(c.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(kPsPerMs);
  EXPECT_EQ(recs[0]->Count(hal::RadioEvent::kPacketReceived), 0);
  EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kPacketReceived), 0);
  EXPECT_EQ(recs[0]->Count(hal::RadioEvent::kPacketSent), 1);
}

TEST_F(MediumTest, OverlappingFramesCollide) {
  Make(QuietChannel());
  SimRadio& a = Add(1, {0, 0, 0});
  SimRadio& b = Add(2, {5, 0, 0});
  SimRadio& c = Add(3, {10, 0, 0});
  ASSERT_TRUE(b.StartReceive(0).ok());
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + 60 * kPsPerUs);  // well inside a's 170 us frame
  ASSERT_TRUE(c.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + kPsPerMs);
  EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kPacketReceived), 0);
  EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kReceiveFailed), 1);
  EXPECT_EQ(medium->counters().collisions, 1u);
  // Back to back without overlap: both fine (b re-enables RX after each).
  recs[1]->on = [&](hal::RadioEvent) { ASSERT_TRUE(b.StartReceive(0).ok()); };
  ASSERT_TRUE(b.StartReceive(0).ok());
  ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + 250 * kPsPerUs);
  ASSERT_TRUE(c.Transmit(kPayload, sizeof kPayload, {}).ok());
  q.RunUntil(q.now_ps() + kPsPerMs);
  EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kPacketReceived), 2);
  EXPECT_EQ(medium->counters().collisions, 1u);
}

TEST_F(MediumTest, CaptureKeepsAMuchStrongerFrame) {
  for (bool capture : {false, true}) {
    radios.clear();
    recs.clear();
    ChannelParams p = QuietChannel();
    p.capture = capture;
    Make(p);
    SimRadio& a = Add(1, {1, 0, 0});   // 1 m from b: strong
    SimRadio& b = Add(2, {0, 0, 0});
    SimRadio& c = Add(3, {20, 0, 0});  // 20 m: 26 dB weaker
    ASSERT_TRUE(b.StartReceive(0).ok());
    ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
    q.RunUntil(q.now_ps() + 60 * kPsPerUs);
    ASSERT_TRUE(c.Transmit(kPayload, sizeof kPayload, {}).ok());
    q.RunUntil(q.now_ps() + kPsPerMs);
    EXPECT_EQ(recs[1]->Count(hal::RadioEvent::kPacketReceived), capture ? 1 : 0) << capture;
  }
}

TEST_F(MediumTest, ClockOffsetReadoutSignAndSsTwrCorrection) {
  Make(QuietChannel());
  Add(1, {0, 0, 0}, +10.0, 5);
  Add(2, {6, 0, 0}, -8.0, 1ull << 39);
  const double corrected = SsTwr(0, 1, 800, true);
  // The initiator (radio 0) read the responder's offset: sender -8 ppm, us +10: -18 ppm.
  EXPECT_NEAR(radios[0]->ReadRxDiagnostics().clock_offset_ppm, -18.0, 0.02);
  EXPECT_NEAR(corrected, 6.0, 0.01);
  // Uncorrected SS-TWR shows the drift error: Ra - Db = 2 ToF + D (eA - eB) with eA, eB the
  // initiator's and responder's frequency offsets, so +(10 - (-8)) ppm * 800 us / 2 = +2.16 m.
  const double raw = SsTwr(0, 1, 800, false);
  EXPECT_NEAR(raw - 6.0, 18e-6 * 800e-6 / 2 * kSpeedOfLight, 0.01);
}

TEST_F(MediumTest, LosRangeNoiseStatistics) {
  ChannelParams p = QuietChannel();
  p.range_noise_m = 0.04;
  Make(p);
  Add(1, {0, 0, 1}, 3.0, 100);
  Add(2, {7, 2, 1}, -4.0, 200);
  const double truth = std::hypot(7.0, 2.0);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int k = 0; k < 1500; ++k) {
    const double r = SsTwr(0, 1);
    if (std::isnan(r)) continue;
    sum += r - truth;
    sum2 += (r - truth) * (r - truth);
    ++n;
  }
  ASSERT_GT(n, 1400);
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.006);
  EXPECT_NEAR(sd, 0.04, 0.006);  // plus ~2 mm of tick quantisation
}

TEST_F(MediumTest, PowerBiasFollowsCoreTable) {
  ChannelParams p = QuietChannel();
  p.power_bias = true;
  Make(p);
  Add(1, {0, 0, 0});
  Add(2, {30, 0, 0});
  const double r = SsTwr(0, 1);
  ASSERT_FALSE(std::isnan(r));
  const double rx = radios[0]->ReadRxDiagnostics().rx_dbm;
  EXPECT_LT(rx, -85.0);
  EXPECT_GT(PowerRangeBiasM(rx), 0.03);
  EXPECT_NEAR(r - 30.0, PowerRangeBiasM(rx), 0.01);
}

TEST_F(MediumTest, WallAddsNlosBiasAndRaisesRxMinusFp) {
  Wall w;
  w.a = {3, -5};
  w.b = {3, 5};
  w.height_m = 3;
  w.rf.bias_min_m = 0.2;
  w.rf.bias_max_m = 0.4;
  Make(QuietChannel(), {w});
  Add(1, {0, 0, 1});
  Add(2, {6, 0, 1});   // behind the wall
  Add(3, {0, 6, 1});   // same side, LOS
  const double nlos = SsTwr(0, 1);
  const hal::RxDiagnostics dn = radios[0]->ReadRxDiagnostics();
  const double los = SsTwr(0, 2);
  const hal::RxDiagnostics dl = radios[0]->ReadRxDiagnostics();
  ASSERT_FALSE(std::isnan(nlos));
  ASSERT_FALSE(std::isnan(los));
  EXPECT_GE(nlos - 6.0, 0.2 - 0.01);
  EXPECT_LE(nlos - 6.0, 0.4 + 0.01);
  EXPECT_NEAR(los, 6.0, 0.01);
  EXPECT_GT(dn.rx_dbm - dn.fp_dbm, 10.0);
  EXPECT_LT(dl.rx_dbm - dl.fp_dbm, 6.0);
  // Stable per link: the same bias again.
  EXPECT_NEAR(SsTwr(0, 1), nlos, 0.01);
  // A wall lower than the link does not count.
  Wall low = w;
  low.height_m = 0.5;
  const Propagation prop(QuietChannel(), {low}, {}, 1);
  EXPECT_EQ(prop.Evaluate({0, 0, 1}, {6, 0, 1}, 1, 2, 5).obstacles, 0);
}

TEST_F(MediumTest, PacketErrorRateGrowsWithDistance) {
  ChannelParams p = QuietChannel();
  p.fading_db = 1.0;
  Make(p);
  SimRadio& a = Add(1, {0, 0, 0});
  std::vector<double> loss;
  for (double d : {10.0, 30.0, 38.0, 45.0}) {
    radios.resize(1);
    recs.resize(1);
    SimRadio& b = Add(2, {d, 0, 0});
    int ok = 0;
    const int n = 400;
    for (int k = 0; k < n; ++k) {
      ASSERT_TRUE(b.StartReceive(0).ok());
      ASSERT_TRUE(a.Transmit(kPayload, sizeof kPayload, {}).ok());
      q.RunUntil(q.now_ps() + kPsPerMs);
      b.Idle();
    }
    ok = recs[1]->Count(hal::RadioEvent::kPacketReceived);
    loss.push_back(1.0 - static_cast<double>(ok) / n);
  }
  EXPECT_LT(loss[0], 0.01);
  for (size_t i = 1; i < loss.size(); ++i) EXPECT_GT(loss[i], loss[i - 1]) << i;
  EXPECT_GT(loss.back(), 0.5);
}

TEST_F(MediumTest, RangeBiasOfBothBoardsAddsToEveryRange) {
  Make(QuietChannel());
  Add(1, {0, 0, 1}, 0, 0, [](SimRadioParams& p) { p.range_bias_m = 0.05; });
  Add(2, {6, 0, 1}, 0, 0, [](SimRadioParams& p) { p.range_bias_m = 0.2; });
  Add(3, {0, 5, 1});
  EXPECT_NEAR(SsTwr(0, 1), 6.0 + 0.25, 0.01);
  EXPECT_NEAR(SsTwr(1, 0), 6.0 + 0.25, 0.01);
  EXPECT_NEAR(SsTwr(0, 2), 5.0 + 0.05, 0.01);
  // A LOS bias, not NLOS: the power gap is the LOS one.
  const hal::RxDiagnostics d = radios[0]->ReadRxDiagnostics();
  EXPECT_NEAR(d.rx_dbm - d.fp_dbm, QuietChannel().los_fp_gap_db, 1e-3);
}

TEST_F(MediumTest, GrossOutliersAtTheConfiguredRateBothWaysWithLosPowers) {
  ChannelParams p = QuietChannel();
  p.outlier_rate = 0.05;
  p.outlier_min_m = 0.5;
  p.outlier_max_m = 2.0;
  Make(p);
  Add(1, {0, 0, 1}, 0, 0, [](SimRadioParams& r) { r.initiator = true; });
  Add(2, {7, 0, 1});
  int n = 0, shorter = 0, longer = 0;
  for (int k = 0; k < 2000; ++k) {
    const double r = SsTwr(0, 1);
    if (std::isnan(r)) continue;
    ++n;
    const double e = r - 7.0;
    if (std::fabs(e) > 0.01) {
      EXPECT_GE(std::fabs(e), 0.5 - 0.01) << e;
      EXPECT_LE(std::fabs(e), 2.0 + 0.01) << e;
      ++(e < 0 ? shorter : longer);
    }
    // The frame is fine and its powers are those of LOS: the power test cannot see an outlier.
    const hal::RxDiagnostics d = radios[0]->ReadRxDiagnostics();
    EXPECT_NEAR(d.rx_dbm - d.fp_dbm, p.los_fp_gap_db, 1e-3);
  }
  ASSERT_EQ(n, 2000);
  // 5 % of 2000 = 100 expected (binomial sd 10): a generous band, and both directions.
  EXPECT_GE(shorter + longer, 60);
  EXPECT_LE(shorter + longer, 140);
  EXPECT_GE(shorter, 25);
  EXPECT_GE(longer, 25);
}

TEST_F(MediumTest, ShortOutlierNeverGivesANegativeRange) {
  ChannelParams p = QuietChannel();
  p.outlier_rate = 1.0;
  p.outlier_min_m = 3.0;
  p.outlier_max_m = 3.0;
  Make(p);
  Add(1, {0, 0, 1}, 0, 0, [](SimRadioParams& r) { r.initiator = true; });
  Add(2, {1, 0, 1});
  int shorter = 0;
  for (int k = 0; k < 200; ++k) {
    const double r = SsTwr(0, 1);
    ASSERT_FALSE(std::isnan(r));
    if (r < 1.0) {
      ++shorter;
      EXPECT_NEAR(r, 0.0, 0.01);
    } else {
      EXPECT_NEAR(r, 4.0, 0.01);
    }
  }
  EXPECT_GT(shorter, 50);
}

TEST_F(MediumTest, NoOutliersWhereNoInitiatorReceives) {
  ChannelParams p = QuietChannel();
  p.outlier_rate = 0.5;
  Make(p);
  Add(1, {0, 0, 1});
  Add(2, {7, 0, 1});
  for (int k = 0; k < 100; ++k) EXPECT_NEAR(SsTwr(0, 1), 7.0, 0.01);
}

TEST_F(MediumTest, WithoutDiagnosticsPowersAreUnknownButRangingWorks) {
  Make(QuietChannel());
  Add(1, {0, 0, 1}, 5.0, 0, [](SimRadioParams& r) { r.diagnostics = false; });
  Add(2, {6, 0, 1}, -3.0);
  const double r = SsTwr(0, 1);
  EXPECT_NEAR(r, 6.0, 0.01);  // with the clock-offset correction, which still works
  const hal::RxDiagnostics d = radios[0]->ReadRxDiagnostics();
  EXPECT_TRUE(std::isnan(d.rx_dbm));
  EXPECT_TRUE(std::isnan(d.fp_dbm));
  EXPECT_NEAR(d.clock_offset_ppm, -8.0, 0.05);
  // The other board still has its diagnostics.
  SsTwr(1, 0);
  EXPECT_TRUE(std::isfinite(radios[1]->ReadRxDiagnostics().rx_dbm));
}

std::vector<TraceRecord> RunTraffic(uint64_t seed) {
  EventQueue q;
  ChannelParams p;  // all randomness on
  Medium m(q, p, {}, {}, seed);
  std::vector<TraceRecord> trace;
  m.SetTraceSink([&](const TraceRecord& r) { trace.push_back(r); });
  std::vector<std::unique_ptr<SimRadio>> radios;
  for (uint32_t i = 0; i < 4; ++i) {
    SimRadioParams rp;
    rp.id = i + 1;
    rp.clock.initial_ppm = 3.0 * i - 4.0;
    rp.clock.drift_ppm_per_sqrt_s = 0.1;
    rp.clock.seed = Mix64(seed + i);
    rp.clock.start_ticks = Mix64(seed * 31 + i) & kDeviceTimeMask;
    const Eigen::Vector3d pos(3.0 * i, 1.0 * (i % 2), 1.5);
    rp.position = [pos](int64_t) { return pos; };
    radios.push_back(std::make_unique<SimRadio>(m, rp));
  }
  // Radio 0 broadcasts every 2 ms; the others listen, answer after a delay that depends on their
  // id, so answers sometimes overlap.
  for (int k = 0; k < 50; ++k) {
    for (size_t i = 1; i < radios.size(); ++i) EXPECT_TRUE(radios[i]->StartReceive(1500).ok());
    EXPECT_TRUE(radios[0]->Transmit(kPayload, sizeof kPayload, {}).ok());
    q.RunUntil(q.now_ps() + 400 * kPsPerUs);
    for (size_t i = 1; i < radios.size(); ++i) {
      hal::TxRequest r;
      r.delayed = true;
      r.tx_time_ticks = DeviceTimeAdd(radios[i]->DeviceTime(), static_cast<int64_t>(i) * 9000 + k * 50);
      // Ignored: a radio whose previous answer is still pending refuses ("transmitter busy"); that
      // refusal is part of the traffic whose trace must be deterministic.
      radios[i]->Transmit(kPayload, 4, r).IgnoreError();
    }
    EXPECT_TRUE(radios[0]->StartReceive(0).ok());
    q.RunUntil(q.now_ps() + 1600 * kPsPerUs);
  }
  return trace;
}

TEST(MediumDeterminism, SameSeedSameTraceOtherSeedDifferent) {
  const auto a = RunTraffic(42);
  const auto b = RunTraffic(42);
  const auto c = RunTraffic(43);
  ASSERT_GT(a.size(), 200u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

}  // namespace
}  // namespace uwb::sim
