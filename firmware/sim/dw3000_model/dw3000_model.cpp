#include "firmware/sim/dw3000_model/dw3000_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/time/device_time.h"

namespace uwb::sim {
namespace {

using dwregs::Reg;

// IEEE 802.15.4 FCS: CRC-16, polynomial x^16 + x^12 + x^5 + 1, LSB first, initial value 0.
uint16_t Fcs(const uint8_t* data, size_t len) {
  uint16_t crc = 0;
  for (size_t i = 0; i < len; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b)
      crc = (crc & 1) ? static_cast<uint16_t>((crc >> 1) ^ 0x8408) : crc >> 1;
  }
  return crc;
}

bool Overlaps(const Reg& r, uint8_t file, uint16_t offset, size_t len) {
  return r.file == file && offset < r.offset + r.len && r.offset < offset + len;
}

// SYS_STATE byte 2 in each state: IDLE_PLL and TX are the API's values, the rest the model's.
uint32_t PmscState(Dw3000State s) {
  switch (s) {
    case Dw3000State::kIdlePll: return dwregs::kPmscIdlePll;
    case Dw3000State::kTx: return dwregs::kPmscTx;
    case Dw3000State::kRx: return 0x12;
    case Dw3000State::kIdleRc: return 0x01;
    default: return 0x00;
  }
}

double PowerA(hal::Prf prf) {
  return prf == hal::Prf::k64MHz ? dwregs::kPowerAPrf64 : dwregs::kPowerAPrf16;
}

}  // namespace

Dw3000Model::Dw3000Model(SimRadio& phy, EventQueue& queue, uint32_t dev_id, const Dw3000Otp& otp,
                         bool has_wakeup_line)
    : phy_(phy), queue_(queue), dev_id_(dev_id), otp_(otp), has_wakeup_line_(has_wakeup_line) {
  phy_.SetEventSink(this);
  ResetRegisters();
}

Dw3000Model::~Dw3000Model() {
  phy_.SetEventSink(nullptr);
}

uint64_t Dw3000Model::Peek(const Reg& r) const {
  uint64_t v = 0;
  for (size_t i = r.len; i-- > 0;) v = (v << 8) | file_[r.file][r.offset + i];
  return v;
}

void Dw3000Model::Set(const Reg& r, uint64_t v) {
  for (size_t i = 0; i < r.len; ++i)
    file_[r.file][r.offset + i] = static_cast<uint8_t>(v >> (8 * i));
}

void Dw3000Model::ResetRegisters() {
  for (auto& f : file_) f.fill(0);
  tx_buf_.fill(0);
  rx_buf_.fill(0);
  Set(dwregs::kDevId, dev_id_);
  pll_locking_ = false;
  w4r_ = false;
  phy_.Idle();
  phy_.SetAntennaDelays(0, 0);
}

hal::PhyConfig Dw3000Model::DecodedPhy() const {
  hal::PhyConfig p;
  const uint32_t chan = static_cast<uint32_t>(Peek(dwregs::kChanCtrl));
  p.channel = (chan & dwregs::kChanCtrlRfChan9) ? 9 : 5;
  switch ((chan & dwregs::kChanCtrlSfdMask) >> dwregs::kChanCtrlSfdShift) {
    case dwregs::kSfdIeee8: p.sfd = hal::SfdType::kIeee8; break;
    case dwregs::kSfdDecawave8: p.sfd = hal::SfdType::kDecawave8; break;
    case dwregs::kSfdDecawave16: p.sfd = hal::SfdType::kDecawave16; break;
    default: p.sfd = hal::SfdType::kIeee4z8; break;
  }
  p.preamble_code =
      static_cast<uint8_t>((chan & dwregs::kChanCtrlTxPcodeMask) >> dwregs::kChanCtrlTxPcodeShift);
  p.prf = p.preamble_code <= 8 ? hal::Prf::k16MHz : hal::Prf::k64MHz;  // the code implies the PRF
  const uint32_t fctrl = static_cast<uint32_t>(Peek(dwregs::kTxFctrl));
  p.preamble_length =
      dwregs::PreambleSymbols((fctrl & dwregs::kTxFctrlTxpsrMask) >> dwregs::kTxFctrlTxpsrShift);
  p.data_rate = (fctrl & dwregs::kTxFctrlTxbr) ? hal::DataRate::k6M8bps : hal::DataRate::k850kbps;
  const uint32_t cfg = static_cast<uint32_t>(Peek(dwregs::kSysCfg));
  p.phr_rate = (cfg & dwregs::kSysCfgPhr6M8) ? hal::PhrRate::kDataRate : hal::PhrRate::kStandard;
  p.sts_length =
      (cfg & dwregs::kSysCfgCpSpcMask) != 0
          ? static_cast<uint16_t>(((Peek(dwregs::kStsCfg) & dwregs::kStsCfgLenMask) + 1) *
                                  dwregs::kStsLenUnitSymbols)
          : 0;
  return p;
}

bool Dw3000Model::IrqLevel() const {
  return faults_.irq_stuck_high || irq_level_;
}

void Dw3000Model::UpdateIrq(bool defer) {
  const bool level = ((Peek(dwregs::kSysStatus) & Peek(dwregs::kSysEnable)) != 0 ||
                      (Peek(dwregs::kSysStatusHi) & Peek(dwregs::kSysEnableHi)) != 0) &&
                     state_ != Dw3000State::kSleep && state_ != Dw3000State::kOff;
  const bool rising = level && !irq_level_;
  irq_level_ = level;
  if (!rising || faults_.irq_stuck_high) return;  // a stuck line shows no edges
  ++counters_.irq_edges;
  if (!irq_handler_) return;
  if (defer) {
    queue_.Schedule(queue_.now_ps(), [this] {
      if (IrqLevel() && irq_handler_) irq_handler_();
    });
  } else {
    irq_handler_();
  }
}

void Dw3000Model::SetReset(bool asserted) {
  if (asserted) {
    state_ = Dw3000State::kOff;
    ResetRegisters();
  } else if (state_ == Dw3000State::kOff) {
    state_ = Dw3000State::kInitRc;
    boot_polls_left_ = kBootPolls;
  }
  UpdateIrq(true);
}

bool Dw3000Model::SetWakeup(bool high) {
  if (!has_wakeup_line_) return false;
  if (high && state_ == Dw3000State::kSleep && (Peek(dwregs::kAnaCfg) & dwregs::kAnaWakeWup) != 0) {
    BeginWake();
  }
  return true;
}

void Dw3000Model::EnterSleep() {
  aon_ = file_;
  phy_.Idle();
  const uint32_t ana = static_cast<uint32_t>(Peek(dwregs::kAnaCfg));
  for (auto& f : file_) f.fill(0);
  tx_buf_.fill(0);
  Set(dwregs::kAnaCfg, ana);  // the wake-up sources are in the always-on domain
  Set(dwregs::kDevId, dev_id_);
  state_ = Dw3000State::kSleep;
  irq_level_ = false;
}

void Dw3000Model::BeginWake() {
  state_ = Dw3000State::kInitRc;
  boot_polls_left_ = kBootPolls;
}

Status Dw3000Model::Transfer(const uint8_t* header, size_t header_len, const uint8_t* tx,
                             uint8_t* rx, size_t len) {
  ++counters_.transactions;
  if (header == nullptr || header_len == 0 || header_len > 2) {
    ++counters_.bad_transactions;
    return Status(StatusCode::kInvalidArgument, "SPI header must be 1 or 2 bytes");
  }
  if (faults_.miso != MisoFault::kNone || state_ == Dw3000State::kOff ||
      state_ == Dw3000State::kSleep) {
    if (rx != nullptr) std::memset(rx, faults_.miso == MisoFault::kAllOnes ? 0xFF : 0x00, len);
    // Chip select low wakes a sleeping chip configured for it.
    if (state_ == Dw3000State::kSleep && (Peek(dwregs::kAnaCfg) & dwregs::kAnaWakeCsn) != 0)
      BeginWake();
    return Status::Ok();
  }
  in_transfer_ = true;
  const uint8_t h0 = header[0];
  const bool write = (h0 & dwregs::kHdrWrite) != 0;
  const uint8_t file = static_cast<uint8_t>((h0 & dwregs::kHdrFileMask) >> dwregs::kHdrFileShift);
  if ((h0 & dwregs::kHdrFullAddress) == 0) {
    if ((h0 & dwregs::kHdrFastCommandBit) != 0) {
      if (!write || header_len != 1 || len != 0) {
        ++counters_.bad_transactions;
      } else {
        FastCommand(file);
      }
    } else if (header_len != 1) {
      ++counters_.bad_transactions;
    } else if (write) {
      if (tx != nullptr) WriteBytes(file, 0, tx, len);
    } else if (rx != nullptr) {
      ReadBytes(file, 0, rx, len);
    }
  } else if (header_len != 2) {
    ++counters_.bad_transactions;
  } else {
    const uint16_t offset = static_cast<uint16_t>(((h0 & dwregs::kHdrOffsetBit6) << 6) |
                                                  (header[1] >> dwregs::kHdrOffsetLowShift));
    const uint8_t mode = header[1] & dwregs::kHdrModeMask;
    if (mode == dwregs::kModePlain) {
      if (write && tx != nullptr) WriteBytes(file, offset, tx, len);
      if (!write && rx != nullptr) ReadBytes(file, offset, rx, len);
    } else {
      const size_t width = mode == dwregs::kModeAndOr8 ? 1 : mode == dwregs::kModeAndOr16 ? 2 : 4;
      if (!write || tx == nullptr || len != 2 * width || offset + width > 128) {
        ++counters_.bad_transactions;
      } else {
        uint8_t v[4];
        ReadBytes(file, offset, v, width);
        for (size_t i = 0; i < width; ++i)
          v[i] = static_cast<uint8_t>((v[i] & tx[i]) | tx[width + i]);
        WriteBytes(file, offset, v, width);
      }
    }
  }
  in_transfer_ = false;
  UpdateIrq(true);
  return Status::Ok();
}

void Dw3000Model::ReadBytes(uint8_t file, uint16_t offset, uint8_t* out, size_t len) {
  if (file == dwregs::kRxBuffer0File || file == dwregs::kTxBufferFile) {
    const auto& buf = file == dwregs::kRxBuffer0File ? rx_buf_ : tx_buf_;
    for (size_t i = 0; i < len; ++i) out[i] = offset + i < buf.size() ? buf[offset + i] : 0;
    return;
  }
  // Dynamic registers.
  if (Overlaps(dwregs::kSysTime, file, offset, len)) {
    Set(dwregs::kSysTime, (phy_.DeviceTime() >> dwregs::kSysTimeShift) & dwregs::kSysTimeMask);
  }
  if (Overlaps(dwregs::kSysStatus, file, offset, len)) {
    if (state_ == Dw3000State::kInitRc && boot_polls_left_ > 0 && --boot_polls_left_ == 0) {
      state_ = Dw3000State::kIdleRc;
      if ((aon_[dwregs::kAonDigCfg.file][dwregs::kAonDigCfg.offset] & dwregs::kOnwakeAonDld) != 0) {
        file_ = aon_;  // restore the saved configuration
        aon_ = {};
        Set(dwregs::kSysStatus, 0);
        phy_.SetAntennaDelays(
            static_cast<uint16_t>(Peek(dwregs::kTxAntd)),
            static_cast<uint16_t>(Peek(dwregs::kCiaConf) & dwregs::kCiaConfRxAntdMask));
      }
      StatusSet(dwregs::kStatusRcInit | dwregs::kStatusSpiRdy);
    } else if (pll_locking_ && !faults_.pll_never_locks && pll_polls_left_ > 0 &&
               --pll_polls_left_ == 0) {
      pll_locking_ = false;
      state_ = Dw3000State::kIdlePll;
      Set(dwregs::kPllStatus, Peek(dwregs::kPllStatus) | dwregs::kPllStatusLock);
      StatusSet(dwregs::kStatusCpLock);
    }
  }
  if (Overlaps(dwregs::kRxCalSts, file, offset, len) && pgf_polls_left_ > 0 &&
      --pgf_polls_left_ == 0) {
    const bool ok = pgf_ldos_on_ && !faults_.pgf_cal_fails;
    Set(dwregs::kRxCalSts, dwregs::kRxCalStsDone);
    Set(dwregs::kRxCalResI, ok ? kPgfCalResultOk : dwregs::kRxCalResultFail);
    Set(dwregs::kRxCalResQ, ok ? kPgfCalResultOk : dwregs::kRxCalResultFail);
  }
  if (Overlaps(dwregs::kSysState, file, offset, len)) {
    // TX_STATE: the model reports 0x2 (busy) while a transmission is pending; the code is the
    // model's, the driver only tells 0 (idle) from busy.
    const uint32_t tx_state = state_ == Dw3000State::kTx && !tx_err_ ? 0x2 : 0;
    Set(dwregs::kSysState, tx_err_ ? dwregs::kSysStateTxErr
                                   : (PmscState(state_) << dwregs::kSysStatePmscShift) | tx_state);
  }
  for (size_t i = 0; i < len; ++i) out[i] = offset + i < 128 ? file_[file][offset + i] : 0;
}

void Dw3000Model::WriteBytes(uint8_t file, uint16_t offset, const uint8_t* data, size_t len) {
  if (file == dwregs::kRxBuffer0File || file == dwregs::kTxBufferFile) {
    auto& buf = file == dwregs::kRxBuffer0File ? rx_buf_ : tx_buf_;
    for (size_t i = 0; i < len && offset + i < buf.size(); ++i) buf[offset + i] = data[i];
    return;
  }
  for (size_t i = 0; i < len && offset + i < 128; ++i) {
    const size_t o = offset + i;
    const bool w1c = (file == dwregs::kSysStatus.file && o >= dwregs::kSysStatus.offset &&
                      o < dwregs::kSysStatusHi.offset + dwregs::kSysStatusHi.len) ||
                     Overlaps(dwregs::kRxCalSts, file, static_cast<uint16_t>(o), 1);
    const bool read_only = (file == dwregs::kDevId.file && o < dwregs::kDevId.len) ||
                           Overlaps(dwregs::kSysTime, file, static_cast<uint16_t>(o), 1) ||
                           Overlaps(dwregs::kRxTime, file, static_cast<uint16_t>(o), 1) ||
                           Overlaps(dwregs::kTxTime, file, static_cast<uint16_t>(o), 1);
    if (w1c) {
      file_[file][o] = static_cast<uint8_t>(file_[file][o] & ~data[i]);
    } else if (!read_only) {
      file_[file][o] = data[i];
    }
  }
  AfterWrite(file, offset, len);
}

void Dw3000Model::AfterWrite(uint8_t file, uint16_t offset, size_t len) {
  if (Overlaps(dwregs::kTxAntd, file, offset, len) ||
      Overlaps(dwregs::kCiaConf, file, offset, len)) {
    phy_.SetAntennaDelays(
        static_cast<uint16_t>(Peek(dwregs::kTxAntd)),
        static_cast<uint16_t>(Peek(dwregs::kCiaConf) & dwregs::kCiaConfRxAntdMask));
  }
  if (Overlaps(dwregs::kOtpCfg, file, offset, len) &&
      (Peek(dwregs::kOtpCfg) & dwregs::kOtpCfgRead) != 0) {
    uint32_t word = 0;
    switch (static_cast<uint16_t>(Peek(dwregs::kOtpAddr))) {
      case dwregs::kOtpLdoTuneLo: word = otp_.ldo_tune_lo; break;
      case dwregs::kOtpLdoTuneHi: word = otp_.ldo_tune_hi; break;
      case dwregs::kOtpBiasTune: word = otp_.bias_tune; break;
      case dwregs::kOtpPartId: word = otp_.part_id; break;
      case dwregs::kOtpLotIdLo: word = otp_.lot_id_lo; break;
      case dwregs::kOtpLotIdHi: word = otp_.lot_id_hi; break;
      case dwregs::kOtpXtalTrim: word = otp_.xtal_trim; break;
      default: break;
    }
    Set(dwregs::kOtpRdata, word);
  }
  if (Overlaps(dwregs::kRxCalCfg, file, offset, len)) {
    const uint32_t cfg = static_cast<uint32_t>(Peek(dwregs::kRxCalCfg));
    if ((cfg & dwregs::kRxCalEn) != 0 && (cfg & dwregs::kRxCalModeMask) == dwregs::kRxCalModeCal &&
        pgf_polls_left_ == 0 && state_ == Dw3000State::kIdlePll) {
      const uint32_t need = dwregs::kLdoVddms1En | dwregs::kLdoVddms3En | dwregs::kLdoVddif2En;
      pgf_ldos_on_ = (Peek(dwregs::kLdoCtrl) & need) == need;
      pgf_polls_left_ = kPgfCalPolls;
    }
  }
  if (Overlaps(dwregs::kPllCal, file, offset, len) &&
      (Peek(dwregs::kPllCal) & dwregs::kPllCalEn) != 0 &&
      (Peek(dwregs::kSeqCtrl) & dwregs::kSeqAinit2Idle) != 0 &&
      (state_ == Dw3000State::kIdleRc || state_ == Dw3000State::kIdlePll)) {
    state_ = Dw3000State::kIdleRc;
    Set(dwregs::kPllStatus, 0);
    pll_locking_ = true;
    pll_polls_left_ = kPllLockPolls;
  }
  if (Overlaps(dwregs::kAonCtrl, file, offset, len) &&
      (Peek(dwregs::kAonCtrl) & dwregs::kAonArraySave) != 0 &&
      (Peek(dwregs::kAnaCfg) & dwregs::kAnaSleepEn) != 0) {
    EnterSleep();
  }
}

uint32_t Dw3000Model::RxTimeoutUs() const {
  const uint32_t pretoc = static_cast<uint32_t>(Peek(dwregs::kDtune1PreToc));
  if (pretoc == 0) return 0;
  const hal::PhyConfig p = DecodedPhy();
  const double sym = p.prf == hal::Prf::k64MHz ? dwregs::kPreambleSymbolSecondsPrf64
                                               : dwregs::kPreambleSymbolSecondsPrf16;
  const uint32_t pac =
      dwregs::PacSymbols(static_cast<uint32_t>(Peek(dwregs::kDtune0)) & dwregs::kDtune0PacMask);
  return static_cast<uint32_t>(std::ceil(pretoc * pac * sym * 1e6));
}

void Dw3000Model::FastCommand(uint8_t cmd) {
  ++counters_.fast_commands[cmd & 0x1F];
  const bool can_run =
      state_ == Dw3000State::kIdlePll || state_ == Dw3000State::kRx || state_ == Dw3000State::kTx;
  switch (static_cast<dwregs::FastCmd>(cmd)) {
    case dwregs::FastCmd::kTxRxOff:
      phy_.Idle();
      w4r_ = false;
      tx_err_ = false;
      if (can_run) state_ = Dw3000State::kIdlePll;
      Set(dwregs::kSysStatus,
          Peek(dwregs::kSysStatus) &
              ~static_cast<uint64_t>(dwregs::kStatusAllTx | dwregs::kStatusAllRxGood |
                                     dwregs::kStatusAllRxErr | dwregs::kStatusAllRxTo));
      return;
    case dwregs::FastCmd::kClrIrqs:
      Set(dwregs::kSysStatus, 0);
      Set(dwregs::kSysStatusHi, 0);
      return;
    case dwregs::FastCmd::kTx:
    case dwregs::FastCmd::kDtx:
    case dwregs::FastCmd::kTxW4r:
    case dwregs::FastCmd::kDtxW4r:
      if (state_ != Dw3000State::kIdlePll && state_ != Dw3000State::kRx) break;
      StartTx(cmd == static_cast<uint8_t>(dwregs::FastCmd::kDtx) ||
                  cmd == static_cast<uint8_t>(dwregs::FastCmd::kDtxW4r),
              cmd == static_cast<uint8_t>(dwregs::FastCmd::kTxW4r) ||
                  cmd == static_cast<uint8_t>(dwregs::FastCmd::kDtxW4r));
      return;
    case dwregs::FastCmd::kRx: {
      if (!can_run || state_ == Dw3000State::kTx) break;
      const hal::PhyConfig p = DecodedPhy();
      if (!(p == phy_.phy())) {
        if (!phy_.Configure(p).ok()) break;
        ++counters_.phy_reconfigurations;
      }
      if (!phy_.StartReceive(RxTimeoutUs()).ok()) break;
      state_ = Dw3000State::kRx;
      return;
    }
    default: break;
  }
  ++counters_.ignored_commands;
}

void Dw3000Model::StartTx(bool delayed, bool w4r) {
  const hal::PhyConfig p = DecodedPhy();
  if (!(p == phy_.phy())) {
    if (!phy_.Configure(p).ok()) {
      ++counters_.ignored_commands;
      return;
    }
    ++counters_.phy_reconfigurations;
  }
  phy_.Idle();
  const uint32_t flen = static_cast<uint32_t>(Peek(dwregs::kTxFctrl)) & dwregs::kTxFctrlFlenMask;
  const size_t payload = flen >= 2 ? flen - 2 : 0;
  hal::TxRequest req;
  req.delayed = delayed;
  req.tx_time_ticks = (Peek(dwregs::kDxTime) & dwregs::kDxTimeMask) << dwregs::kSysTimeShift;
  req.rx_after_tx = w4r;
  if (w4r) {
    const uint32_t uus = static_cast<uint32_t>(Peek(dwregs::kAckResp)) & dwregs::kAckRespW4rTimMask;
    req.rx_after_tx_delay_us = static_cast<uint32_t>(std::lround(uus * dwregs::kUusSeconds * 1e6));
    req.rx_timeout_us = RxTimeoutUs();
  }
  if (delayed && faults_.next_delayed_tx_late) {
    faults_.next_delayed_tx_late = false;
    StatusSet(dwregs::kStatusHpdWarn);
    state_ = Dw3000State::kTx;  // the real chip would wait for the counter to wrap
    return;
  }
  const Status s =
      phy_.Transmit(tx_buf_.data(), std::min<size_t>(payload, hal::kMaxFramePayloadBytes), req);
  if (!s.ok()) {
    if (delayed) {
      // SimRadio refused it as late: behind us -> HPDWARN; ahead but inside the preamble -> TXERR.
      const int64_t ahead = DeviceTimeDiff(DelayedTxTime(req.tx_time_ticks), phy_.DeviceTime());
      if (ahead < 0) {
        StatusSet(dwregs::kStatusHpdWarn);
      } else {
        tx_err_ = true;
      }
      state_ = Dw3000State::kTx;
    } else {
      ++counters_.ignored_commands;
    }
    return;
  }
  w4r_ = w4r;
  state_ = Dw3000State::kTx;
}

void Dw3000Model::FillRxDiagnostics() {
  const hal::RxDiagnostics d = phy_.ReadRxDiagnostics();
  const hal::PhyConfig p = phy_.phy();
  const uint32_t n = std::min<uint32_t>(p.preamble_length, dwregs::kIpNaccMask);
  Set(dwregs::kRxFinfo,
      (Peek(dwregs::kRxFinfo) & ~static_cast<uint64_t>(dwregs::kRxFinfoRxpaccMask)) |
          (static_cast<uint64_t>(n) << dwregs::kRxFinfoRxpaccShift));
  Set(dwregs::kIpDiag12, n);
  // Invert the power formulas of dw3000_regs.h; raise DGC_DECISION until C fits its 17 bits.
  uint32_t dgc = 0;
  double c = 0, fsum = 0;
  if (std::isfinite(d.rx_dbm) && std::isfinite(d.fp_dbm)) {
    const double a = PowerA(p.prf);
    for (dgc = 0; dgc <= 7; ++dgc) {
      c = std::pow(10.0, (d.rx_dbm + a - dwregs::kPowerDgcStepDb * dgc) / 10.0) * n * n /
          dwregs::kPowerCScale;
      if (c <= dwregs::kIpChannelAreaMask || dgc == 7) break;
    }
    fsum = std::pow(10.0, (d.fp_dbm + a - dwregs::kPowerDgcStepDb * dgc) / 10.0) * n * n;
  }
  const double f = std::sqrt(fsum / 3.0) * dwregs::kFpAmpFractionScale;
  const uint32_t fi = static_cast<uint32_t>(std::min<double>(std::lround(f), dwregs::kIpFpAmpMask));
  Set(dwregs::kIpDiag1,
      static_cast<uint32_t>(std::min<double>(std::lround(c), dwregs::kIpChannelAreaMask)));
  Set(dwregs::kIpDiag2, fi);
  Set(dwregs::kIpDiag3, fi);
  Set(dwregs::kIpDiag4, fi);
  Set(dwregs::kDgcDbg, static_cast<uint32_t>(dgc) << dwregs::kDgcDecisionShift);
  const long coe = std::lround(static_cast<double>(d.clock_offset_ppm) / dwregs::kCoePpmLsb);
  const long lim = static_cast<long>(dwregs::kCoePpmSignBit);
  Set(dwregs::kCiaDiag0,
      static_cast<uint32_t>(std::clamp(coe, -lim, lim - 1)) & dwregs::kCoePpmMask);
}

void Dw3000Model::OnRadioEvent(hal::RadioEvent e) {
  using namespace dwregs;
  switch (e) {
    case hal::RadioEvent::kPacketSent:
      Set(kTxTime, phy_.TxTimestamp());
      StatusSet(kStatusTxFrb | kStatusTxPrs | kStatusTxPhs | kStatusTxFrs);
      state_ = w4r_ ? Dw3000State::kRx : Dw3000State::kIdlePll;
      w4r_ = false;
      break;
    case hal::RadioEvent::kPacketReceived: {
      state_ = Dw3000State::kIdlePll;
      const RxFault fault = faults_.next_rx;
      faults_.next_rx = RxFault::kNone;
      switch (fault) {
        case RxFault::kPhr: StatusSet(kStatusRxPrd | kStatusRxSfdd | kStatusRxPhe); break;
        case RxFault::kFcs:
          StatusSet(kStatusRxPrd | kStatusRxSfdd | kStatusRxPhd | kStatusRxFr | kStatusRxFce);
          break;
        case RxFault::kSfdTimeout: StatusSet(kStatusRxPrd | kStatusRxSto); break;
        case RxFault::kPreambleReject:
          Set(kSysStatusHi, Peek(kSysStatusHi) | kStatusHiRxPrej);
          StatusSet(kStatusRxPrd);
          break;
        case RxFault::kPreambleTimeout: StatusSet(kStatusRxPto); break;
        case RxFault::kNone: {
          uint8_t payload[hal::kMaxFramePayloadBytes];
          const size_t n = phy_.ReadRxFrame(payload, sizeof(payload));
          std::copy(payload, payload + n, rx_buf_.begin());
          const uint16_t fcs = Fcs(payload, n);
          rx_buf_[n] = static_cast<uint8_t>(fcs);
          rx_buf_[n + 1] = static_cast<uint8_t>(fcs >> 8);
          Set(kRxFinfo, n + 2);
          Set(kRxTime, phy_.RxTimestamp());
          FillRxDiagnostics();
          StatusSet(kStatusRxPrd | kStatusRxSfdd | kStatusCiaDone | kStatusRxPhd | kStatusRxFr |
                    kStatusRxFcg);
          break;
        }
      }
      break;
    }
    case hal::RadioEvent::kReceiveFailed:
      state_ = Dw3000State::kIdlePll;
      StatusSet(kStatusRxPrd | kStatusRxSfdd | kStatusRxPhd | kStatusRxFr | kStatusRxFce);
      break;
    case hal::RadioEvent::kReceiveTimeout:
      state_ = Dw3000State::kIdlePll;
      StatusSet(kStatusRxPto);
      break;
    case hal::RadioEvent::kTimeout: break;
  }
  UpdateIrq(false);
}

}  // namespace uwb::sim
