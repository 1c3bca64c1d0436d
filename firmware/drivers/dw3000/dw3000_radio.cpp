// Dw3000Radio: configuration, TX, RX, timestamps, diagnostics and the interrupt service.
#include "firmware/drivers/dw3000/dw3000_radio.h"

#include <cmath>
#include <cstring>

#include "core/time/device_time.h"
#include "firmware/drivers/dw3000/dw3000_diagnostics.h"

namespace uwb::drivers::dw3000 {
namespace {

constexpr uint32_t kFcsBytes = 2;
constexpr uint32_t kServiceRounds = 8;  // events handled per OnIrq()/Poll() call at most
constexpr uint32_t kEnabledEvents =
    regs::kStatusTxFrs | regs::kStatusRxFcg | regs::kStatusAllRxErr | regs::kStatusAllRxTo;

uint32_t SfdCode(hal::SfdType t) {
  switch (t) {
    case hal::SfdType::kIeee8: return regs::kSfdIeee8;
    case hal::SfdType::kDecawave8: return regs::kSfdDecawave8;
    case hal::SfdType::kDecawave16: return regs::kSfdDecawave16;
    case hal::SfdType::kIeee4z8: return regs::kSfdIeee4z8;
  }
  return regs::kSfdDecawave8;
}

double PreambleSymbolSeconds(hal::Prf prf) {
  return prf == hal::Prf::k64MHz ? regs::kPreambleSymbolSecondsPrf64
                                 : regs::kPreambleSymbolSecondsPrf16;
}

uint32_t UsToUus(uint32_t us) {
  return static_cast<uint32_t>(std::lround(static_cast<double>(us) * 1e-6 / regs::kUusSeconds));
}

}  // namespace

Status Dw3000Radio::Configure(const hal::PhyConfig& phy) {
  if (phy.channel != 5 && phy.channel != 9) {
    return Fail(StatusCode::kInvalidArgument, "configure: channel %u (the DW3000 has 5 and 9)",
                static_cast<unsigned>(phy.channel));
  }
  if (regs::TxpsrCode(phy.preamble_length) == 0) {
    return Fail(StatusCode::kInvalidArgument, "configure: preamble length %u not encodable",
                static_cast<unsigned>(phy.preamble_length));
  }
  const bool prf64 = phy.prf == hal::Prf::k64MHz;
  if (prf64 ? (phy.preamble_code < 9 || phy.preamble_code > 24)
            : (phy.preamble_code < 1 || phy.preamble_code > 8)) {
    return Fail(StatusCode::kInvalidArgument,
                "configure: preamble code %u does not match PRF%s (1..8 at PRF16, 9..24 at PRF64)",
                static_cast<unsigned>(phy.preamble_code), prf64 ? "64" : "16");
  }
  if (phy.sts_length != 0 && (phy.sts_length < 32 || phy.sts_length > 2048 ||
                              phy.sts_length % regs::kStsLenUnitSymbols != 0)) {
    return Fail(StatusCode::kInvalidArgument,
                "configure: STS length %u (0, or 32..2048 in steps of 8)",
                static_cast<unsigned>(phy.sts_length));
  }
  if (!ready_ || asleep_) {
    phy_ = phy;  // applied by Init() / Wake()
    return Status::Ok();
  }
  Idle();
  const bool relock = phy.channel != phy_.channel;
  phy_ = phy;
  ApplyPhy(phy_);
  if (!relock) return Status::Ok();
  const Status s = LockPll();
  if (!s.ok()) return s;
  return CalibratePgf("configure");
}

void Dw3000Radio::ApplyPhy(const hal::PhyConfig& phy) {
  const uint32_t ch9 = phy.channel == 9 ? regs::kChanCtrlRfChan9 : 0;
  spi_.Write(regs::kChanCtrl,
             ch9 | (SfdCode(phy.sfd) << regs::kChanCtrlSfdShift) |
                 (static_cast<uint32_t>(phy.preamble_code) << regs::kChanCtrlTxPcodeShift) |
                 (static_cast<uint32_t>(phy.preamble_code) << regs::kChanCtrlRxPcodeShift));
  spi_.AndOr(regs::kTxFctrl, ~(regs::kTxFctrlTxbr | regs::kTxFctrlTxpsrMask),
             (phy.data_rate == hal::DataRate::k6M8bps ? regs::kTxFctrlTxbr : 0) |
                 (regs::TxpsrCode(phy.preamble_length) << regs::kTxFctrlTxpsrShift));
  const bool sts = phy.sts_length != 0;
  spi_.AndOr(
      regs::kSysCfg,
      ~(regs::kSysCfgPhr6M8 | regs::kSysCfgPhrMode | regs::kSysCfgCpSpcMask | regs::kSysCfgCiaSts),
      regs::kSysCfgCiaIpatov | (phy.phr_rate == hal::PhrRate::kDataRate ? regs::kSysCfgPhr6M8 : 0) |
          (sts ? (1u << regs::kSysCfgCpSpcShift) | regs::kSysCfgCiaSts : 0));
  if (sts) spi_.Write(regs::kStsCfg, phy.sts_length / regs::kStsLenUnitSymbols - 1);
  spi_.AndOr(regs::kDtune0, ~regs::kDtune0PacMask, regs::PacCode(phy.preamble_length));
  spi_.Write(regs::kTxCtrlHi, phy.channel == 9 ? regs::kTxCtrlHiCh9 : regs::kTxCtrlHiCh5);
  spi_.Write(regs::kLdoRloadB1, regs::kLdoRloadB1Value);
  spi_.Write(regs::kTxCtrlLoB2, regs::kTxCtrlLoB2Value);
  spi_.Write(regs::kTxPower, phy.channel == 9 ? regs::kTxPowerCh9 : regs::kTxPowerCh5);
  spi_.Write(regs::kPllCfg, phy.channel == 9 ? regs::kPllCfgCh9 : regs::kPllCfgCh5);
}

void Dw3000Radio::SetAntennaDelays(uint16_t tx_ticks, uint16_t rx_ticks) {
  tx_antd_ = tx_ticks;
  rx_antd_ = rx_ticks;
  if (asleep_) return;  // Wake() writes them
  spi_.Write(regs::kTxAntd, tx_ticks);
  spi_.AndOr(regs::kCiaConf, ~regs::kCiaConfRxAntdMask, rx_ticks);
}

uint64_t Dw3000Radio::DeviceTime() const {
  return (spi_.Read(regs::kSysTime) & regs::kSysTimeMask) << regs::kSysTimeShift;
}

void Dw3000Radio::ClearStatus(uint32_t bits) {
  spi_.Write(regs::kSysStatus, bits);
}

void Dw3000Radio::Deliver(hal::RadioEvent e) {
  if (sink_ != nullptr) sink_->OnRadioEvent(e);
}

Status Dw3000Radio::EncodeRxTimeout(uint32_t timeout_us, uint32_t* pretoc) const {
  *pretoc = 0;
  if (timeout_us == 0) return Status::Ok();
  const double pac_s =
      regs::PacSymbols(regs::PacCode(phy_.preamble_length)) * PreambleSymbolSeconds(phy_.prf);
  const double n = std::ceil(static_cast<double>(timeout_us) * 1e-6 / pac_s);
  if (n > regs::kPreTocMax) {
    return Status(StatusCode::kInvalidArgument,
                  "RX timeout beyond the preamble-detect timeout range (65535 PACs)");
  }
  *pretoc = static_cast<uint32_t>(n);
  return Status::Ok();
}

Status Dw3000Radio::Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& req) {
  if (len > hal::kMaxFramePayloadBytes || (len > 0 && payload == nullptr)) {
    return Fail(StatusCode::kInvalidArgument, "transmit: %u bytes (at most %u)",
                static_cast<unsigned>(len), static_cast<unsigned>(hal::kMaxFramePayloadBytes));
  }
  if (!ready_ || asleep_) return Status(StatusCode::kFailedPrecondition, "transmit: radio not up");
  if (tx_pending_) return Status(StatusCode::kFailedPrecondition, "transmitter busy");
  uint32_t pretoc = 0;
  if (req.rx_after_tx) {
    const Status s = EncodeRxTimeout(req.rx_timeout_us, &pretoc);
    if (!s.ok()) return s;
  }
  spi_.FastCommand(regs::FastCmd::kTxRxOff);  // leave RX (the chip cannot TX while receiving)
  ClearStatus(regs::kStatusAllTx | regs::kStatusHpdWarn | regs::kStatusAllRxGood |
              regs::kStatusAllRxErr | regs::kStatusAllRxTo);
  if (len > 0) spi_.Write(regs::kTxBufferFile, 0, payload, len);
  spi_.AndOr(regs::kTxFctrl, ~(regs::kTxFctrlFlenMask | regs::kTxFctrlTxbOffsetMask),
             static_cast<uint32_t>(len + kFcsBytes));
  if (req.rx_after_tx) {
    spi_.AndOr(regs::kAckResp, ~regs::kAckRespW4rTimMask,
               UsToUus(req.rx_after_tx_delay_us) & regs::kAckRespW4rTimMask);
    spi_.Write(regs::kDtune1PreToc, pretoc);
  }
  if (req.delayed) {
    spi_.Write(regs::kDxTime,
               static_cast<uint32_t>(req.tx_time_ticks >> regs::kSysTimeShift) & regs::kDxTimeMask);
    spi_.FastCommand(req.rx_after_tx ? regs::FastCmd::kDtxW4r : regs::FastCmd::kDtx);
    // Late: HPDWARN (the time is behind us, more than half the 2^40 period ahead) or the
    // sequencer stuck in TX with the transmitter idle (too close to start the preamble).
    const uint32_t st = static_cast<uint32_t>(spi_.Read(regs::kSysStatus));
    const bool hpdwarn = (st & regs::kStatusHpdWarn) != 0;
    const bool tx_err =
        !hpdwarn && static_cast<uint32_t>(spi_.Read(regs::kSysState)) == regs::kSysStateTxErr;
    if (hpdwarn || tx_err) {
      spi_.FastCommand(regs::FastCmd::kTxRxOff);
      ClearStatus(regs::kStatusHpdWarn | regs::kStatusAllTx);
      ++counters_.late_tx;
      const uint64_t now = DeviceTime();
      return Fail(StatusCode::kFailedPrecondition,
                  "delayed TX is late (%s): DX_TIME 0x%010llX, SYS_TIME 0x%010llX",
                  hpdwarn ? "HPDWARN: time passed" : "SYS_STATE TXERR: too close to start",
                  static_cast<unsigned long long>(DelayedTxTime(req.tx_time_ticks)),
                  static_cast<unsigned long long>(now));
    }
  } else {
    spi_.FastCommand(req.rx_after_tx ? regs::FastCmd::kTxW4r : regs::FastCmd::kTx);
  }
  tx_pending_ = true;
  return Status::Ok();
}

Status Dw3000Radio::StartReceive(uint32_t timeout_us) {
  if (!ready_ || asleep_) return Status(StatusCode::kFailedPrecondition, "receive: radio not up");
  if (tx_pending_) return Status(StatusCode::kFailedPrecondition, "transmitter busy");
  uint32_t pretoc = 0;
  const Status s = EncodeRxTimeout(timeout_us, &pretoc);
  if (!s.ok()) return s;
  spi_.FastCommand(regs::FastCmd::kTxRxOff);
  ClearStatus(regs::kStatusAllRxGood | regs::kStatusAllRxErr | regs::kStatusAllRxTo);
  spi_.Write(regs::kDtune1PreToc, pretoc);
  spi_.FastCommand(regs::FastCmd::kRx);
  return Status::Ok();
}

void Dw3000Radio::Idle() {
  tx_pending_ = false;
  if (!ready_ || asleep_) return;
  spi_.FastCommand(regs::FastCmd::kTxRxOff);
  ClearStatus(regs::kStatusAllTx | regs::kStatusHpdWarn | regs::kStatusAllRxGood |
              regs::kStatusAllRxErr | regs::kStatusAllRxTo);
}

size_t Dw3000Radio::ReadRxFrame(uint8_t* out, size_t capacity) const {
  if (rx_len_ == 0 || out == nullptr || capacity < rx_len_) return 0;
  std::memcpy(out, rx_buf_.data(), rx_len_);
  return rx_len_;
}

void Dw3000Radio::HandleRxGood() {
  const uint32_t finfo = static_cast<uint32_t>(spi_.Read(regs::kRxFinfo));
  const uint32_t psdu = finfo & regs::kRxFinfoFlenMask;
  rx_len_ = psdu >= kFcsBytes && psdu <= hal::kMaxPsduBytes ? psdu - kFcsBytes : 0;
  if (rx_len_ > 0) spi_.Read(regs::kRxBuffer0File, 0, rx_buf_.data(), rx_len_);
  rx_timestamp_ = spi_.Read(regs::kRxTime);
  CiaReadings r;
  r.channel_area = static_cast<uint32_t>(spi_.Read(regs::kIpDiag1)) & regs::kIpChannelAreaMask;
  r.f1 = static_cast<uint32_t>(spi_.Read(regs::kIpDiag2)) & regs::kIpFpAmpMask;
  r.f2 = static_cast<uint32_t>(spi_.Read(regs::kIpDiag3)) & regs::kIpFpAmpMask;
  r.f3 = static_cast<uint32_t>(spi_.Read(regs::kIpDiag4)) & regs::kIpFpAmpMask;
  r.accumulated = static_cast<uint32_t>(spi_.Read(regs::kIpDiag12)) & regs::kIpNaccMask;
  r.dgc_decision = (static_cast<uint32_t>(spi_.Read(regs::kDgcDbg)) & regs::kDgcDecisionMask) >>
                   regs::kDgcDecisionShift;
  r.coe_ppm = static_cast<uint32_t>(spi_.Read(regs::kCiaDiag0)) & regs::kCoePpmMask;
  diagnostics_.rx_dbm = RxPowerDbm(r, phy_.prf);
  diagnostics_.fp_dbm = FirstPathPowerDbm(r, phy_.prf);
  diagnostics_.clock_offset_ppm = ClockOffsetPpm(r.coe_ppm);
}

Status Dw3000Radio::CheckAlive() {
  if (!ready_ || asleep_) return Status(StatusCode::kFailedPrecondition, "check: radio not up");
  const uint32_t dev = static_cast<uint32_t>(spi_.Read(regs::kDevId));
  if (dev == otp_.dev_id) return Status::Ok();
  health_ =
      FailInto(health_message_, StatusCode::kUnavailable,
               "DEV_ID read 0x%08X, was 0x%08X at bring-up (module lost: reset or unplugged?)",
               static_cast<unsigned>(dev), static_cast<unsigned>(otp_.dev_id));
  return health_;
}

void Dw3000Radio::OnIrq() {
  Service(true);
}
void Dw3000Radio::Poll() {
  Service(false);
}

void Dw3000Radio::Service(bool from_irq) {
  if (in_service_ || !ready_ || asleep_) return;
  in_service_ = true;
  for (uint32_t round = 0; round < kServiceRounds; ++round) {
    const uint64_t both = spi_.Read(regs::kSysStatusAll);
    const uint32_t st = static_cast<uint32_t>(both);
    const uint32_t st_hi = static_cast<uint32_t>(both >> 32) & regs::kStatusHiRxPrej;
    if ((st & regs::kStatusReservedMask) != 0) {
      // Not the chip talking (module unplugged, MISO floating): deliver nothing.
      if (health_.ok()) {
        health_ = FailInto(health_message_, StatusCode::kUnavailable,
                           "SYS_STATUS read 0x%08X has reserved bits set (module unplugged or MISO "
                           "floating?); Init() again once it answers",
                           static_cast<unsigned>(st));
      }
      break;
    }
    const uint32_t ev = st & kEnabledEvents;
    if (ev == 0 && st_hi == 0) {
      if (from_irq && round == 0 && pins_.IrqLevel()) {
        ++counters_.spurious_irqs;
        if (++stuck_count_ >= kStuckIrqLimit && health_.ok()) {
          health_ = FailInto(health_message_, StatusCode::kUnavailable,
                             "IRQ line stuck high: %u calls with no enabled event "
                             "(SYS_STATUS 0x%08X); check the IRQ wiring, service with Poll()",
                             static_cast<unsigned>(stuck_count_), static_cast<unsigned>(st));
        }
      }
      break;
    }
    stuck_count_ = 0;
    if ((ev & regs::kStatusTxFrs) != 0) {
      ClearStatus(regs::kStatusAllTx);
      tx_pending_ = false;
      tx_timestamp_ = spi_.Read(regs::kTxTime);
      Deliver(hal::RadioEvent::kPacketSent);
    } else if ((ev & regs::kStatusRxFcg) != 0) {
      HandleRxGood();
      ClearStatus(st & regs::kStatusAllRxGood);
      Deliver(hal::RadioEvent::kPacketReceived);
    } else if ((ev & regs::kStatusAllRxErr) != 0 || st_hi != 0) {
      // Error recovery: TRXOFF resets the receiver; the sink re-arms it.
      spi_.FastCommand(regs::FastCmd::kTxRxOff);
      ClearStatus(st & (regs::kStatusAllRxErr | regs::kStatusAllRxGood));
      if (st_hi != 0) spi_.Write(regs::kSysStatusHi, st_hi);
      ++counters_.rx_errors;
      Deliver(hal::RadioEvent::kReceiveFailed);
    } else {
      ClearStatus(st & (regs::kStatusAllRxTo | regs::kStatusAllRxGood));
      Deliver(hal::RadioEvent::kReceiveTimeout);
    }
  }
  if (!spi_.bus_status().ok() && health_.ok()) health_ = spi_.bus_status();
  in_service_ = false;
}

}  // namespace uwb::drivers::dw3000
