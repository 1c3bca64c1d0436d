// The DW3000 driver against the register-level model: bring-up and its faults, the PHY table,
// delayed TX at the truncated time, true timestamps, injected faults, sleep/wake and a two-board
// exchange on one Medium.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/time/device_time.h"
#include "firmware/sim/dw3000_model/dw3000_test_bench.h"

namespace uwb::sim {
namespace {

namespace regs = drivers::dw3000::regs;
using hal::RadioEvent;

bool Contains(const Status& s, const std::string& what) {
  return std::string(s.message()).find(what) != std::string::npos;
}

TEST(Dw3000BringUp, ReachesIdlePllWithOtpApplied) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  ASSERT_TRUE(d.driver.Init().ok()) << d.driver.Init().message();
  EXPECT_EQ(d.model.state(), Dw3000State::kIdlePll);
  EXPECT_FALSE(d.model.slow_clock());  // fast SPI only after the PLL locked
  const Dw3000Otp otp;
  EXPECT_EQ(d.driver.otp().dev_id, regs::kDevIdDw3110);
  EXPECT_EQ(d.driver.otp().part_id, otp.part_id);
  EXPECT_EQ(d.driver.otp().lot_id, (uint64_t{otp.lot_id_hi} << 32) | otp.lot_id_lo);
  EXPECT_EQ(d.driver.otp().bias_tune, 0x0F);
  EXPECT_TRUE(d.driver.otp().xtal_trim_from_otp);
  EXPECT_EQ(d.model.Peek(regs::kXtal), otp.xtal_trim);
  EXPECT_EQ(d.model.Peek(regs::kTxAntd), 16385u);
  EXPECT_EQ(d.model.Peek(regs::kCiaConf) & 0xFFFF, 16385u);
  EXPECT_EQ(d.model.phy().configured_tx_antenna_delay(), 16385);
  EXPECT_NE(d.model.Peek(regs::kSysEnable) & regs::kStatusRxFcg, 0u);
  EXPECT_EQ(d.model.counters().bad_transactions, 0u);
}

TEST(Dw3000BringUp, EmptyOtpTrimFallsBackToDefault) {
  DwBench b;
  Dw3000Otp otp;
  otp.xtal_trim = 0;
  DwBoard& d = b.Add(1, {0, 0, 0}, 0, 0, regs::kDevIdDw3120, otp);
  ASSERT_TRUE(d.driver.Init().ok());
  EXPECT_FALSE(d.driver.otp().xtal_trim_from_otp);
  EXPECT_EQ(d.model.Peek(regs::kXtal), regs::kDefaultXtalTrim);
}

TEST(Dw3000BringUp, UnpluggedModuleReadingAllOnes) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  d.model.faults().miso = MisoFault::kAllOnes;
  const Status s = d.driver.Init();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(s, "DEV_ID read 0xFFFFFFFF")) << s.message();
  EXPECT_TRUE(Contains(s, "all ones")) << s.message();
  EXPECT_FALSE(d.driver.ready());
  EXPECT_EQ(d.driver.StartReceive(0).code(), StatusCode::kFailedPrecondition);
  // Plugged back in: bring-up recovers.
  d.model.faults().miso = MisoFault::kNone;
  EXPECT_TRUE(d.driver.Init().ok());
}

TEST(Dw3000BringUp, DeadBusReadingAllZeros) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  d.model.faults().miso = MisoFault::kAllZeros;
  const Status s = d.driver.Init();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(s, "IDLE_RC")) << s.message();
  EXPECT_TRUE(Contains(s, "SYS_STATUS 0x00000000")) << s.message();
  EXPECT_TRUE(Contains(s, "all zeros")) << s.message();
}

TEST(Dw3000BringUp, WrongPartIsNamed) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0}, 0, 0, 0xDECA0130);  // a DW1000
  const Status s = d.driver.Init();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(s, "DEV_ID read 0xDECA0130")) << s.message();
  EXPECT_TRUE(Contains(s, "not a DW3000")) << s.message();
}

TEST(Dw3000BringUp, PllThatNeverLocks) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  d.model.faults().pll_never_locks = true;
  const Status s = d.driver.Init();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(s, "PLL did not lock")) << s.message();
  EXPECT_TRUE(Contains(s, "PLL_STATUS 0x00000000")) << s.message();
  EXPECT_TRUE(d.model.slow_clock());
  d.model.faults().pll_never_locks = false;
  EXPECT_TRUE(d.driver.Init().ok());
}

TEST(Dw3000BringUp, FailedPgfCalibrationIsReported) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  d.model.faults().pgf_cal_fails = true;
  const Status s = d.driver.Init();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(s, "bring-up: RX PGF calibration failed (RX_CAL_RESI 0x1FFFFFFF"))
      << s.message();
  d.model.faults().pgf_cal_fails = false;
  ASSERT_TRUE(d.driver.Init().ok());
  EXPECT_EQ(d.model.Peek(regs::kRxCalResI), kPgfCalResultOk);
  EXPECT_EQ(d.model.Peek(regs::kLdoCtrl), 0u);   // the LDOs it turned on are restored
  EXPECT_EQ(d.model.Peek(regs::kRxCalSts), 0u);  // status cleared
}

// Random SPI traffic at the model: it never reads or writes out of bounds (ASan in CI) and counts
// exactly the transactions the header format makes malformed.
TEST(Dw3000Model, RandomTransactionsAreDecodedOrCountedAsMalformed) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  ASSERT_TRUE(d.driver.Init().ok());
  std::mt19937 rng(42);
  std::vector<uint8_t> tx(1100), rx(1100);
  uint64_t malformed = 0;
  const uint64_t before = d.model.counters().bad_transactions;
  for (int i = 0; i < 20000; ++i) {
    uint8_t hdr[3] = {static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()), 0};
    const size_t hlen = rng() % 4;
    size_t len = rng() % 3 == 0 ? rng() % 1100 : rng() % 9;
    for (size_t k = 0; k < len; ++k) tx[k] = static_cast<uint8_t>(rng());
    const bool write = (hdr[0] & 0x80) != 0;
    // Keep the chip awake and out of reset-like states: no writes to the AON/sleep file.
    if (write && ((hdr[0] >> 1) & 0x1F) == 0x0A) hdr[0] &= 0x7F;
    const bool w = (hdr[0] & 0x80) != 0;
    const bool full = (hdr[0] & 0x40) != 0;
    bool bad;
    if (hlen == 0 || hlen > 2) {
      bad = true;
    } else if (!full) {
      const bool fast = (hdr[0] & 0x01) != 0;
      bad = fast ? (!w || hlen != 1 || len != 0) : hlen != 1;
    } else if (hlen != 2) {
      bad = true;
    } else {
      const unsigned mode = hdr[1] & 3;
      const size_t width = mode == 1 ? 1 : mode == 2 ? 2 : 4;
      const unsigned offset = ((hdr[0] & 1u) << 6) | (hdr[1] >> 2);
      bad = mode != 0 && (!w || len != 2 * width || offset + width > 128);
    }
    malformed += bad;
    const Status s = d.model.Transfer(hlen == 0 ? nullptr : hdr, hlen, w ? tx.data() : nullptr,
                                      w ? nullptr : rx.data(), len);
    EXPECT_EQ(s.ok(), hlen == 1 || hlen == 2);
  }
  EXPECT_EQ(d.model.counters().bad_transactions - before, malformed);
  EXPECT_GT(malformed, 1000u);
}

// Raw field values typed from the User Manual tables, independent of the driver's encoders.
uint32_t ManualTxpsr(uint16_t plen) {
  switch (plen) {
    case 32: return 0x4;
    case 64: return 0x1;
    case 128: return 0x5;
    case 256: return 0x9;
    case 512: return 0xD;
    case 1024: return 0x2;
    case 1536: return 0x6;
    case 2048: return 0xA;
    default: return 0x3;  // 4096
  }
}
uint32_t ManualPac(uint16_t plen) {
  return plen <= 64 ? 3 : plen == 128 ? 0 : plen == 256 ? 1 : 2;
}

TEST(Dw3000Configure, EveryPhyTableEntryRoundTripsIntoTheRegisters) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  ASSERT_TRUE(d.driver.Init().ok());
  int checked = 0;
  for (uint8_t ch : {5, 9}) {
    for (auto [prf, code] :
         {std::pair{hal::Prf::k16MHz, uint8_t{3}}, std::pair{hal::Prf::k16MHz, uint8_t{8}},
          std::pair{hal::Prf::k64MHz, uint8_t{9}}, std::pair{hal::Prf::k64MHz, uint8_t{12}},
          std::pair{hal::Prf::k64MHz, uint8_t{24}}}) {
      for (uint16_t plen : {32, 64, 128, 256, 512, 1024, 1536, 2048, 4096}) {
        for (auto rate : {hal::DataRate::k850kbps, hal::DataRate::k6M8bps}) {
          for (auto sfd : {hal::SfdType::kIeee8, hal::SfdType::kDecawave8,
                           hal::SfdType::kDecawave16, hal::SfdType::kIeee4z8}) {
            for (auto phr : {hal::PhrRate::kStandard, hal::PhrRate::kDataRate}) {
              for (uint16_t sts : {0, 64, 2048}) {
                hal::PhyConfig p;
                p.channel = ch;
                p.prf = prf;
                p.preamble_code = code;
                p.preamble_length = plen;
                p.data_rate = rate;
                p.sfd = sfd;
                p.phr_rate = phr;
                p.sts_length = sts;
                ASSERT_TRUE(d.driver.Configure(p).ok());
                ASSERT_EQ(d.model.DecodedPhy(), p) << int(ch) << " " << int(code) << " " << plen;
                const uint32_t chan = static_cast<uint32_t>(d.model.Peek(regs::kChanCtrl));
                EXPECT_EQ(chan & 1u, ch == 9 ? 1u : 0u);
                EXPECT_EQ((chan >> 1) & 3u, static_cast<uint32_t>(sfd));
                EXPECT_EQ((chan >> 3) & 0x1Fu, code);
                EXPECT_EQ((chan >> 8) & 0x1Fu, code);
                const uint32_t fctrl = static_cast<uint32_t>(d.model.Peek(regs::kTxFctrl));
                EXPECT_EQ((fctrl >> 12) & 0xFu, ManualTxpsr(plen));
                EXPECT_EQ((fctrl >> 10) & 1u, rate == hal::DataRate::k6M8bps ? 1u : 0u);
                const uint32_t cfg = static_cast<uint32_t>(d.model.Peek(regs::kSysCfg));
                EXPECT_EQ((cfg >> 5) & 1u, phr == hal::PhrRate::kDataRate ? 1u : 0u);
                EXPECT_EQ((cfg >> 12) & 3u, sts != 0 ? 1u : 0u);
                if (sts != 0) {
                  EXPECT_EQ(d.model.Peek(regs::kStsCfg) & 0xFF, sts / 8u - 1);
                }
                EXPECT_EQ(d.model.Peek(regs::kDtune0) & 3u, ManualPac(plen));
                EXPECT_EQ(d.model.Peek(regs::kTxCtrlHi) & 0x3F, 0x34u);  // PG delay
                EXPECT_EQ(d.model.Peek(regs::kTxCtrlHi), ch == 9 ? 0x1C010034u : 0x1C071134u);
                EXPECT_EQ(d.model.Peek(regs::kTxPower), ch == 9 ? 0xFEFEFEFEu : 0xFDFDFDFDu);
                EXPECT_EQ(d.model.Peek(regs::kPllCfg), ch == 9 ? 0x0F3Cu : 0x1F3Cu);
                EXPECT_EQ(d.model.state(), Dw3000State::kIdlePll);
                ++checked;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(checked, 2 * 5 * 9 * 2 * 4 * 2 * 3);
  EXPECT_EQ(d.model.counters().bad_transactions, 0u);
}

TEST(Dw3000Configure, RejectsWhatTheChipCannotDoAndKeepsTheOldConfig) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0});
  ASSERT_TRUE(d.driver.Init().ok());
  const hal::PhyConfig good = d.driver.phy();
  hal::PhyConfig p = good;
  p.channel = 7;
  Status s = d.driver.Configure(p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(s, "channel 7")) << s.message();
  p = good;
  p.preamble_code = 3;  // a PRF16 code at PRF64
  EXPECT_TRUE(Contains(d.driver.Configure(p), "preamble code 3"))
      << d.driver.Configure(p).message();
  p = good;
  p.preamble_length = 100;
  EXPECT_EQ(d.driver.Configure(p).code(), StatusCode::kInvalidArgument);
  p = good;
  p.sts_length = 20;
  EXPECT_EQ(d.driver.Configure(p).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(d.driver.phy(), good);
  EXPECT_EQ(d.model.DecodedPhy(), good);
}

// Two boards 3 m apart, same crystal, same start: RX - TX = time of flight.
class Dw3000Pair : public ::testing::Test {
 protected:
  void SetUp() override {
    a = &bench.Add(1, {0, 0, 0});
    c = &bench.Add(2, {3, 0, 0});
    ASSERT_TRUE(a->driver.Init().ok());
    ASSERT_TRUE(c->driver.Init().ok());
  }
  DwBench bench;
  DwBoard* a = nullptr;
  DwBoard* c = nullptr;
};

TEST_F(Dw3000Pair, DelayedTxLeavesAtTheTruncatedTimeAndTimestampsAreTrue) {
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  const uint64_t now = a->driver.DeviceTime();
  const uint64_t want = WrapDeviceTime(now + 70000000 + 301);  // ~1.1 ms ahead, not on 512
  hal::TxRequest r;
  r.delayed = true;
  r.tx_time_ticks = want;
  const uint8_t frame[5] = {1, 2, 3, 4, 5};
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, r).ok());
  bench.RunFor(0.01);
  ASSERT_EQ(a->log.Count(RadioEvent::kPacketSent), 1);
  ASSERT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
  EXPECT_EQ(a->driver.TxTimestamp(), WrapDeviceTime(DelayedTxTime(want) + 16385));
  EXPECT_EQ(a->driver.TxTimestamp() % 512, 16385u % 512);
  // The driver reports exactly what the model's RF side knows.
  EXPECT_EQ(a->driver.TxTimestamp(), a->phy.TxTimestamp());
  EXPECT_EQ(c->driver.RxTimestamp(), c->phy.RxTimestamp());
  const double tof_ticks =
      static_cast<double>(DeviceTimeDiff(c->driver.RxTimestamp(), a->driver.TxTimestamp()));
  EXPECT_NEAR(tof_ticks, MetresToDeviceTicks(3.0), 1.0);
  uint8_t got[8] = {};
  ASSERT_EQ(c->driver.ReadRxFrame(got, sizeof got), sizeof frame);
  EXPECT_EQ(std::vector<uint8_t>(got, got + 5), std::vector<uint8_t>(frame, frame + 5));
  // RXFLEN counts the 2-byte FCS.
  EXPECT_EQ(c->model.Peek(regs::kRxFinfo) & 0x3FF, 7u);
}

TEST_F(Dw3000Pair, DiagnosticsMatchTheModelsTruth) {
  bench.boards.clear();
  a = &bench.Add(1, {0, 0, 0}, +7.5);
  c = &bench.Add(2, {5, 0, 0}, -4.0);
  ASSERT_TRUE(a->driver.Init().ok());
  ASSERT_TRUE(c->driver.Init().ok());
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  const uint8_t frame[3] = {9, 8, 7};
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.01);
  ASSERT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
  const hal::RxDiagnostics truth = c->phy.ReadRxDiagnostics();
  const hal::RxDiagnostics got = c->driver.ReadRxDiagnostics();
  EXPECT_FLOAT_EQ(got.clock_offset_ppm, truth.clock_offset_ppm);
  EXPECT_NEAR(got.clock_offset_ppm, 11.5, 0.02);
  EXPECT_NEAR(got.rx_dbm, truth.rx_dbm, 0.3);
  EXPECT_NEAR(got.fp_dbm, truth.fp_dbm, 0.05);
}

TEST_F(Dw3000Pair, LateDelayedTxIsRefusedAndNothingIsSent) {
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  bench.RunFor(0.001);
  hal::TxRequest r;
  r.delayed = true;
  r.tx_time_ticks = WrapDeviceTime(a->driver.DeviceTime() - 100000);
  const uint8_t frame[2] = {1, 2};
  const Status s = a->driver.Transmit(frame, sizeof frame, r);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(s, "late (HPDWARN")) << s.message();
  // Ahead, but closer than the preamble takes (PLEN128: ~138 us): TXERR.
  r.tx_time_ticks = WrapDeviceTime(a->driver.DeviceTime() + 20 * 63898);
  const Status close = a->driver.Transmit(frame, sizeof frame, r);
  EXPECT_EQ(close.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(close, "TXERR")) << close.message();
  // Injected: the chip says HPDWARN although the time was fine.
  a->model.faults().next_delayed_tx_late = true;
  r.tx_time_ticks = WrapDeviceTime(a->driver.DeviceTime() + 100000000);
  EXPECT_EQ(a->driver.Transmit(frame, sizeof frame, r).code(), StatusCode::kFailedPrecondition);
  bench.RunFor(0.01);
  EXPECT_EQ(bench.medium.counters().frames_sent, 0u);
  EXPECT_EQ(a->log.events.size(), 0u);
  EXPECT_EQ(a->driver.counters().late_tx, 3u);
  // Recovered: the next transmission goes out.
  r.tx_time_ticks = WrapDeviceTime(a->driver.DeviceTime() + 100000000);
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, r).ok());
  bench.RunFor(0.01);
  EXPECT_EQ(a->log.Count(RadioEvent::kPacketSent), 1);
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
}

TEST_F(Dw3000Pair, IdleCutsATransmissionAndTooLongFramesAreRefused) {
  uint8_t big[hal::kMaxFramePayloadBytes + 1] = {};
  const Status s = a->driver.Transmit(big, sizeof big, {});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(s, "126 bytes")) << s.message();
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  ASSERT_TRUE(a->driver.Transmit(big, hal::kMaxFramePayloadBytes, {}).ok());
  EXPECT_EQ(a->driver.Transmit(big, 1, {}).code(), StatusCode::kFailedPrecondition);  // busy
  EXPECT_EQ(a->driver.StartReceive(0).code(), StatusCode::kFailedPrecondition);
  bench.RunFor(200e-6);  // preamble on the air
  a->driver.Idle();
  bench.RunFor(0.01);
  EXPECT_EQ(a->log.Count(RadioEvent::kPacketSent), 0);
  EXPECT_EQ(c->log.Count(RadioEvent::kReceiveFailed), 1);
  EXPECT_EQ(a->model.state(), Dw3000State::kIdlePll);
  EXPECT_EQ(bench.medium.counters().aborted_tx, 1u);
}

TEST_F(Dw3000Pair, ReceiveTimeoutFiresAfterTheRequestedTime) {
  const int64_t t0 = bench.q.now_ps();
  ASSERT_TRUE(c->driver.StartReceive(300).ok());
  bench.RunFor(0.01);
  ASSERT_EQ(c->log.Count(RadioEvent::kReceiveTimeout), 1);
  const double after_us = (c->log.events[0].first - t0) * 1e-6;
  EXPECT_GE(after_us, 300.0);
  EXPECT_LE(after_us, 300.0 + 8 * 1.0176 + 0.01);  // rounded up to whole PACs (PAC8 at PLEN128)
  EXPECT_EQ(c->model.state(), Dw3000State::kIdlePll);
}

TEST_F(Dw3000Pair, EachRxErrorEndsInReceiveFailedAndRearmsCleanly) {
  const uint8_t frame[4] = {4, 3, 2, 1};
  int expected_failed = 0;
  for (RxFault f : {RxFault::kPhr, RxFault::kFcs, RxFault::kSfdTimeout, RxFault::kPreambleReject}) {
    c->model.faults().next_rx = f;
    ASSERT_TRUE(c->driver.StartReceive(0).ok());
    ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
    bench.RunFor(0.005);
    ++expected_failed;
    EXPECT_EQ(c->log.Count(RadioEvent::kReceiveFailed), expected_failed) << int(f);
    EXPECT_EQ(c->model.Peek(regs::kSysStatus) & (regs::kStatusAllRxErr | regs::kStatusAllRxGood),
              0u);
    EXPECT_EQ(c->model.Peek(regs::kSysStatusHi), 0u);
    EXPECT_FALSE(c->model.IrqLevel());
  }
  EXPECT_EQ(c->driver.counters().rx_errors, 4u);
  c->model.faults().next_rx = RxFault::kPreambleTimeout;
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.005);
  EXPECT_EQ(c->log.Count(RadioEvent::kReceiveTimeout), 1);
  // Re-armed: the next frame is received.
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.005);
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
  EXPECT_EQ(c->driver.RxTimestamp(), c->phy.RxTimestamp());
}

TEST_F(Dw3000Pair, StuckIrqLineIsReportedAndPollKeepsWorking) {
  c->model.faults().irq_stuck_high = true;
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  const uint8_t frame[2] = {1, 1};
  // Level-triggered ISR firing on a stuck line: no event each time.
  for (uint32_t i = 0; i < drivers::dw3000::kStuckIrqLimit; ++i) c->driver.OnIrq();
  EXPECT_EQ(c->driver.health().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(c->driver.health(), "IRQ line stuck high")) << c->driver.health().message();
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.005);
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 0);  // no edge, no service
  c->driver.Poll();
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
  EXPECT_EQ(c->driver.RxTimestamp(), c->phy.RxTimestamp());
}

TEST_F(Dw3000Pair, ModuleLostMidRunIsReportedNotTurnedIntoEventsAndInitRecovers) {
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  c->model.faults().miso = MisoFault::kAllOnes;
  c->driver.Poll();  // SYS_STATUS reads 0xFFFFFFFF: every event bit "set"
  EXPECT_EQ(c->log.events.size(), 0u);
  EXPECT_TRUE(Contains(c->driver.health(), "SYS_STATUS read 0xFFFFFFFF has reserved bits"))
      << c->driver.health().message();
  c->model.faults().miso = MisoFault::kAllZeros;
  const Status s = c->driver.CheckAlive();
  EXPECT_TRUE(Contains(s, "DEV_ID read 0x00000000, was 0xDECA0302")) << s.message();
  c->model.faults().miso = MisoFault::kNone;
  ASSERT_TRUE(c->driver.Init().ok());
  EXPECT_TRUE(c->driver.health().ok());
  EXPECT_TRUE(c->driver.CheckAlive().ok());
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  const uint8_t frame[2] = {5, 5};
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.005);
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
}

TEST_F(Dw3000Pair, SleepAndWakeKeepTheConfiguration) {
  hal::PhyConfig p = a->driver.phy();
  p.channel = 9;
  p.preamble_length = 256;
  p.preamble_code = 10;
  ASSERT_TRUE(a->driver.Configure(p).ok());
  ASSERT_TRUE(c->driver.Configure(p).ok());
  a->driver.SetAntennaDelays(16400, 16410);
  ASSERT_TRUE(a->driver.Sleep().ok());
  EXPECT_EQ(a->model.state(), Dw3000State::kSleep);
  EXPECT_EQ(a->model.Peek(regs::kChanCtrl), 0u);  // the register file is off while asleep
  EXPECT_EQ(a->driver.Transmit(nullptr, 0, {}).code(), StatusCode::kFailedPrecondition);
  bench.RunFor(0.1);
  const uint64_t tx_before = a->model.counters().transactions;
  ASSERT_TRUE(a->driver.Wake().ok()) << a->driver.Wake().message();
  EXPECT_LT(a->model.counters().transactions - tx_before, 40u);  // restored, not rewritten
  EXPECT_EQ(a->model.state(), Dw3000State::kIdlePll);
  EXPECT_EQ(a->model.DecodedPhy(), p);
  EXPECT_EQ(a->model.Peek(regs::kTxAntd), 16400u);
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  const uint8_t frame[3] = {7, 7, 7};
  ASSERT_TRUE(a->driver.Transmit(frame, sizeof frame, {}).ok());
  bench.RunFor(0.005);
  EXPECT_EQ(c->log.Count(RadioEvent::kPacketReceived), 1);
}

TEST(Dw3000Sleep, WakeByChipSelectWithoutAWakeupLine) {
  DwBench b;
  DwBoard& d = b.Add(1, {0, 0, 0}, 0, 0, regs::kDevIdDw3110, {}, /*wakeup_line=*/false);
  ASSERT_TRUE(d.driver.Init().ok());
  ASSERT_TRUE(d.driver.Sleep().ok());
  EXPECT_NE(d.model.Peek(regs::kAnaCfg) & regs::kAnaWakeCsn, 0u);
  ASSERT_TRUE(d.driver.Wake().ok());
  EXPECT_EQ(d.model.state(), Dw3000State::kIdlePll);
  // A module that died while asleep is reported.
  ASSERT_TRUE(d.driver.Sleep().ok());
  d.model.faults().miso = MisoFault::kAllZeros;
  const Status s = d.driver.Wake();
  EXPECT_TRUE(Contains(s, "wake-up: IDLE_RC")) << s.message();
}

TEST_F(Dw3000Pair, SsTwrWithWaitForResponseGivesTheTrueRange) {
  bench.boards.clear();
  a = &bench.Add(1, {0, 0, 0}, +9.0, 123456789);
  c = &bench.Add(2, {4.5, 2.0, 0}, -6.0, 987654321);
  ASSERT_TRUE(a->driver.Init().ok());
  ASSERT_TRUE(c->driver.Init().ok());
  uint64_t poll_rx = 0, resp_tx = 0;
  c->log.on = [&](RadioEvent e) {
    if (e != RadioEvent::kPacketReceived) return;
    poll_rx = c->driver.RxTimestamp();
    hal::TxRequest r;
    r.delayed = true;
    r.tx_time_ticks = DeviceTimeAdd(poll_rx, static_cast<int64_t>(500 * 63897.6));
    const uint8_t resp[4] = {2, 0, 0, 0};
    ASSERT_TRUE(c->driver.Transmit(resp, sizeof resp, r).ok());
  };
  c->log.on = [&, first = c->log.on](RadioEvent e) {
    first(e);
    if (e == RadioEvent::kPacketSent) resp_tx = c->driver.TxTimestamp();
  };
  ASSERT_TRUE(c->driver.StartReceive(0).ok());
  hal::TxRequest poll;
  poll.rx_after_tx = true;
  poll.rx_after_tx_delay_us = 100;
  poll.rx_timeout_us = 2000;
  const uint8_t p[3] = {1, 0, 0};
  ASSERT_TRUE(a->driver.Transmit(p, sizeof p, poll).ok());
  bench.RunFor(0.01);
  ASSERT_EQ(a->log.Count(RadioEvent::kPacketSent), 1);
  ASSERT_EQ(a->log.Count(RadioEvent::kPacketReceived), 1);  // W4R listened by itself
  const double ra =
      static_cast<double>(DeviceTimeDiff(a->driver.RxTimestamp(), a->driver.TxTimestamp()));
  const double db = static_cast<double>(DeviceTimeDiff(resp_tx, poll_rx));
  const double cofs = a->driver.ReadRxDiagnostics().clock_offset_ppm * 1e-6;
  const double range = DeviceTicksToMetres((ra - db * (1 - cofs)) / 2);
  EXPECT_NEAR(range, std::hypot(4.5, 2.0), 0.02);
  EXPECT_EQ(a->model.counters().bad_transactions + c->model.counters().bad_transactions, 0u);
}

}  // namespace
}  // namespace uwb::sim
